//! Declaring a leaf once: [`LeafType`] (name, spec, build) for
//! [`Registry::add`], [`leaf_params!`](crate::leaf_params) for a leaf's
//! parameters (each written once: name, type, default, range, doc), and the
//! [`Condition`] adapter for leaves that answer a question.
//!
//! A parameter's declaration generates the params struct, its `Default`,
//! the [`ParamSpec`]s the loader, `canopy schema` and the language
//! reference read, and `from_config`: the default cannot be written twice.
//!
//! ```
//! use canopy_runtime::leaf_params;
//! use canopy_runtime::params::Params;
//!
//! leaf_params! {
//!     /// Parameters of a hypothetical `wait` leaf.
//!     pub struct WaitParams {
//!         /// how long to wait, s
//!         pub seconds: f64 = 1.5, 0.0..=60.0;
//!         /// give up after this many tries
//!         pub tries: u32 = 3, 1..=10;
//!     }
//! }
//! let specs = WaitParams::specs();
//! assert_eq!(specs[0].name, "seconds");
//! assert_eq!(specs[0].doc, "how long to wait, s");
//! assert_eq!(WaitParams::default().tries, 3);
//! ```

use crate::ir::Value;
use crate::leaf::{BuildError, Ctx, Leaf, LeafConfig, Status};
use crate::registry::{LeafCategory, NodeSpec, ParamSpec, ParamType, Registry};

/// A Rust type a leaf parameter can have: how it is declared (its
/// [`ParamType`]), written as a default, and read from a tree's value.
pub trait ParamValue: Sized {
    /// What a declaration writes as the default (`1.0`, `"left"`, `None`).
    type Default;
    /// What a declaration writes as the range's bounds.
    type Bound;
    /// The declared type, with the range when the declaration gives one.
    fn param_type(range: Option<(Self::Bound, Self::Bound)>) -> ParamType;
    /// The value of a declared default.
    fn from_default(d: Self::Default) -> Self;
    /// The tree-language value (for the spec's default).
    fn to_value(&self) -> Value;
    /// Reads a value the loader validated; `Err`: why not (names no param).
    fn from_value(v: &Value) -> Result<Self, String>;
}

/// The parameter types whose declared default is the value itself: one
/// declaration shape, each with its [`ParamType`] (`|range| ...`) and its
/// conversion to (`|self| ...`) and from (`|value| ...`) the tree's value.
macro_rules! scalar_param {
    ($(#[$doc:meta])* $t:ty, $bound:ty, |$r:pat_param| $ptype:expr, |$s:ident| $to:expr, |$v:ident| $from:expr) => {
        $(#[$doc])*
        impl ParamValue for $t {
            type Default = $t;
            type Bound = $bound;
            fn param_type($r: Option<($bound, $bound)>) -> ParamType {
                $ptype
            }
            fn from_default(d: $t) -> $t {
                d
            }
            fn to_value(&self) -> Value {
                let $s = *self;
                $to
            }
            fn from_value($v: &Value) -> Result<$t, String> {
                $from
            }
        }
    };
}

scalar_param!(
    f64,
    f64,
    |range| ParamType::Float {
        min: range.map(|r| r.0),
        max: range.map(|r| r.1),
    },
    |x| Value::Float(x),
    |v| match v {
        Value::Float(v) => Ok(*v),
        Value::Int(v) => Ok(*v as f64),
        _ => Err("expected a number".into()),
    }
);

fn int_type(range: Option<(i64, i64)>) -> ParamType {
    ParamType::Int {
        min: range.map(|r| r.0),
        max: range.map(|r| r.1),
    }
}

fn int_of(v: &Value) -> Result<i64, String> {
    match v {
        Value::Int(v) => Ok(*v),
        _ => Err("expected an integer".into()),
    }
}

scalar_param!(i64, i64, |range| int_type(range), |n| Value::Int(n), |v| {
    int_of(v)
});
scalar_param!(
    /// A count: declared as an integer, clamped into `u32` (the declared
    /// range lies inside it).
    u32,
    i64,
    |range| int_type(range),
    |n| Value::Int(i64::from(n)),
    |v| Ok(int_of(v)?.clamp(0, i64::from(u32::MAX)) as u32)
);
scalar_param!(
    /// An optional id: declared as an integer where a negative value (the
    /// default `-1`) means none.
    Option<u32>,
    i64,
    |range| int_type(range),
    |n| Value::Int(n.map_or(-1, i64::from)),
    |v| Ok(u32::try_from(int_of(v)?).ok())
);
scalar_param!(
    bool,
    (),
    |_| ParamType::Bool,
    |b| Value::Bool(b),
    |v| match v {
        Value::Bool(v) => Ok(*v),
        _ => Err("expected a boolean".into()),
    }
);

impl ParamValue for String {
    type Default = &'static str;
    type Bound = ();
    fn param_type(_: Option<((), ())>) -> ParamType {
        ParamType::Str { choices: None }
    }
    fn from_default(d: &'static str) -> String {
        d.to_string()
    }
    fn to_value(&self) -> Value {
        Value::Str(self.clone())
    }
    fn from_value(v: &Value) -> Result<String, String> {
        match v {
            Value::Str(v) => Ok(v.clone()),
            _ => Err("expected a string".into()),
        }
    }
}

/// A leaf's parameters as one struct: what [`leaf_params!`](crate::leaf_params)
/// generates (and `()` for a leaf without parameters).
pub trait Params: Default + Sized {
    /// Every parameter's declaration, in declaration order.
    fn specs() -> Vec<ParamSpec>;
    /// The parameters a validated configuration holds.
    fn from_config(cfg: &LeafConfig) -> Result<Self, BuildError>;
    /// Every parameter's value, in declaration order (the defaults test
    /// compares them with the specs).
    fn values(&self) -> Vec<(&'static str, Value)>;
}

impl Params for () {
    fn specs() -> Vec<ParamSpec> {
        Vec::new()
    }
    fn from_config(_: &LeafConfig) -> Result<(), BuildError> {
        Ok(())
    }
    fn values(&self) -> Vec<(&'static str, Value)> {
        Vec::new()
    }
}

/// Two groups of parameters, declared in this order (a leaf's own and
/// those of the algorithm it runs).
impl<A: Params, B: Params> Params for (A, B) {
    fn specs() -> Vec<ParamSpec> {
        let mut v = A::specs();
        v.extend(B::specs());
        v
    }
    fn from_config(cfg: &LeafConfig) -> Result<(A, B), BuildError> {
        Ok((A::from_config(cfg)?, B::from_config(cfg)?))
    }
    fn values(&self) -> Vec<(&'static str, Value)> {
        let mut v = self.0.values();
        v.extend(self.1.values());
        v
    }
}

/// A `///` line as a one-line doc (without the space after `///`).
#[doc(hidden)]
pub fn doc_line(s: &'static str) -> &'static str {
    s.strip_prefix(' ').unwrap_or(s)
}

/// Reads one declared parameter from a configuration.
#[doc(hidden)]
pub fn read<T: ParamValue>(cfg: &LeafConfig, name: &'static str) -> Result<T, BuildError> {
    T::from_value(cfg.value(name)?).map_err(|message| BuildError::Param {
        path: cfg.path.clone(),
        param: name.to_string(),
        message,
    })
}

/// Declares a leaf's parameters once: each field's doc line, name, type,
/// default (or `required`) and, for numbers, inclusive range. Generates
/// the struct, its `Default` and its [`Params`](crate::params::Params)
/// impl (the [`ParamSpec`](crate::ParamSpec)s and `from_config`).
///
/// A field is `/// doc` then `pub name: Type = default, lo..=hi;` (the
/// range only for numbers; a default of more than one token in
/// parentheses), or `pub name: Type = required;` (the loader insists on a
/// value; `Default` holds the type's own default). Types: anything
/// implementing [`ParamValue`](crate::params::ParamValue) — `f64`, `i64`,
/// `u32`, `Option<u32>` (negative: none), `bool`, `String` and choice
/// enums made with [`param_choices!`](crate::param_choices).
#[macro_export]
macro_rules! leaf_params {
    (
        $(#[$meta:meta])*
        $vis:vis struct $name:ident {
            $(
                #[doc = $doc:literal]
                $fvis:vis $field:ident : $ty:ty = $default:tt $(, $lo:literal ..= $hi:literal)? ;
            )*
        }
    ) => {
        $(#[$meta])*
        #[derive(Clone, Debug, PartialEq)]
        $vis struct $name {
            $(
                #[doc = $doc]
                $fvis $field: $ty,
            )*
        }

        impl Default for $name {
            fn default() -> Self {
                $name {
                    $( $field: $crate::leaf_params!(@default $ty, $default), )*
                }
            }
        }

        impl $crate::params::Params for $name {
            fn specs() -> Vec<$crate::ParamSpec> {
                vec![
                    $(
                        $crate::ParamSpec {
                            name: stringify!($field),
                            ty: <$ty as $crate::params::ParamValue>::param_type(
                                $crate::leaf_params!(@range $($lo, $hi)?)
                            ),
                            default: $crate::leaf_params!(@spec_default $ty, $default),
                            doc: $crate::params::doc_line($doc),
                        },
                    )*
                ]
            }

            fn from_config(
                cfg: &$crate::LeafConfig,
            ) -> Result<Self, $crate::BuildError> {
                Ok($name {
                    $( $field: $crate::params::read::<$ty>(cfg, stringify!($field))?, )*
                })
            }

            fn values(&self) -> Vec<(&'static str, $crate::ir::Value)> {
                vec![
                    $(
                        (
                            stringify!($field),
                            $crate::params::ParamValue::to_value(&self.$field),
                        ),
                    )*
                ]
            }
        }
    };
    (@default $ty:ty, required) => { <$ty as Default>::default() };
    (@default $ty:ty, $d:tt) => { <$ty as $crate::params::ParamValue>::from_default($d) };
    (@spec_default $ty:ty, required) => { None };
    (@spec_default $ty:ty, $d:tt) => {
        Some($crate::params::ParamValue::to_value(
            &<$ty as $crate::params::ParamValue>::from_default($d),
        ))
    };
    (@range $lo:literal, $hi:literal) => { Some(($lo, $hi)) };
    (@range) => { None };
}

/// Declares a string parameter type with a fixed set of choices: an enum
/// whose variants each name their literal. The schema offers the literals
/// as an enum; the loader rejects anything else.
///
/// ```
/// canopy_runtime::param_choices! {
///     /// Which way to turn.
///     pub enum Turn { Left = "left", Right = "right" }
/// }
/// use canopy_runtime::params::ParamValue;
/// assert_eq!(Turn::from_value(&canopy_runtime::ir::Value::Str("right".into())), Ok(Turn::Right));
/// ```
#[macro_export]
macro_rules! param_choices {
    (
        $(#[$meta:meta])*
        $vis:vis enum $name:ident { $( $(#[$vmeta:meta])* $variant:ident = $lit:literal ),+ $(,)? }
    ) => {
        $(#[$meta])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq)]
        $vis enum $name { $( $(#[$vmeta])* $variant ),+ }

        impl $name {
            /// Every choice's literal, in declaration order.
            pub const CHOICES: &'static [&'static str] = &[$($lit),+];

            /// The literal naming this choice.
            pub fn label(self) -> &'static str {
                match self { $( $name::$variant => $lit ),+ }
            }
        }

        impl $crate::params::ParamValue for $name {
            type Default = $name;
            type Bound = ();
            fn param_type(_: Option<((), ())>) -> $crate::ParamType {
                $crate::ParamType::Str { choices: Some(Self::CHOICES) }
            }
            fn from_default(d: $name) -> $name {
                d
            }
            fn to_value(&self) -> $crate::ir::Value {
                $crate::ir::Value::Str(self.label().to_string())
            }
            fn from_value(v: &$crate::ir::Value) -> Result<$name, String> {
                match v {
                    $( $crate::ir::Value::Str(s) if s == $lit => Ok($name::$variant), )+
                    $crate::ir::Value::Str(s) => Err(format!(
                        "`{s}` is not one of {}",
                        Self::CHOICES.join(", ")
                    )),
                    _ => Err("expected a string".into()),
                }
            }
        }
    };
}

/// A leaf type declared once: its name, category, doc, parameters and
/// ports make the [`NodeSpec`]; [`LeafType::build`] makes an instance from
/// the parsed parameters. [`Registry::add`] registers it.
pub trait LeafType<C>: Leaf<C> + Sized + 'static {
    crate::leaf_spec! { declare }
    /// Action (default) or condition.
    const CATEGORY: LeafCategory = LeafCategory::Action;

    /// The registry entry.
    fn spec() -> NodeSpec {
        NodeSpec {
            type_name: Self::NAME,
            category: Self::CATEGORY,
            doc: Self::DOC,
            params: Self::Params::specs(),
            ports: Self::ports(),
        }
    }
}

/// Reads the parameters of a leaf type from a configuration, as values
/// (`None`: the params struct's `Default`), for the defaults test.
pub type ParamsProbe = fn(Option<&LeafConfig>) -> Result<Vec<(&'static str, Value)>, BuildError>;

fn probe<P: Params>(cfg: Option<&LeafConfig>) -> Result<Vec<(&'static str, Value)>, BuildError> {
    Ok(match cfg {
        Some(cfg) => P::from_config(cfg)?.values(),
        None => P::default().values(),
    })
}

/// Writes the items every leaf-type trait declares besides `build` — the
/// params type, the name, the one-line doc and the ports — for
/// [`LeafType`], [`Condition`] and the traits built like them (the
/// primitives of canopy-nodes):
///
/// - `leaf_spec! { Params, "name", "doc"; port; port }`: each port a
///   [`PortSpec`](crate::registry::PortSpec) expression (`in_port(...)`, `out_port(...)`);
/// - `leaf_spec! { Params, "name", "doc"; build |p, cfg| expr; port }`:
///   with `build` as well, for a leaf built in one expression;
/// - `leaf_spec! { unit Leaf, "name", "doc" }`: a leaf without parameters
///   or ports, built as the unit struct `Leaf`;
/// - `leaf_spec! { forward T }`: an adapter's, taken from the wrapped `T`;
/// - `leaf_spec! { declare }`: in a trait, the declarations of those items
///   and of `build`.
#[macro_export]
macro_rules! leaf_spec {
    (declare) => {
        /// The parameters (declared with `leaf_params!`, or `()`).
        type Params: $crate::params::Params;
        /// The name trees use (`tag_approach`).
        const NAME: &'static str;
        /// One line for the language reference.
        const DOC: &'static str;
        /// The ports (none by default).
        fn ports() -> ::std::vec::Vec<$crate::registry::PortSpec> {
            ::std::vec::Vec::new()
        }
        /// An instance from its parameters; `cfg` resolves the ports.
        fn build(
            params: Self::Params,
            cfg: &$crate::LeafConfig,
        ) -> Result<Self, $crate::BuildError>;
    };
    (forward $t:ident) => {
        type Params = $t::Params;
        const NAME: &'static str = $t::NAME;
        const DOC: &'static str = $t::DOC;
        fn ports() -> ::std::vec::Vec<$crate::registry::PortSpec> {
            $t::ports()
        }
    };
    (unit $leaf:ident, $name:expr, $doc:expr $(,)?) => {
        type Params = ();
        const NAME: &'static str = $name;
        const DOC: &'static str = $doc;
        fn build(_: (), _: &$crate::LeafConfig) -> Result<Self, $crate::BuildError> {
            Ok($leaf)
        }
    };
    ($params:ty, $name:expr, $doc:expr; build |$p:pat_param, $cfg:pat_param| $build:expr $(; $port:expr)* $(;)?) => {
        $crate::leaf_spec! { $params, $name, $doc $(; $port)* }
        fn build($p: $params, $cfg: &$crate::LeafConfig) -> Result<Self, $crate::BuildError> {
            $build
        }
    };
    ($params:ty, $name:expr, $doc:expr $(; $port:expr)* $(;)?) => {
        type Params = $params;
        const NAME: &'static str = $name;
        const DOC: &'static str = $doc;
        fn ports() -> ::std::vec::Vec<$crate::registry::PortSpec> {
            ::std::vec![$($port),*]
        }
    };
}

impl<C: 'static> Registry<C> {
    /// Registers leaf type `T` (a later registration of its name replaces
    /// the earlier one).
    pub fn add<T: LeafType<C>>(&mut self) {
        self.register_probed(
            T::spec(),
            Box::new(|cfg| {
                let params = T::Params::from_config(cfg)?;
                Ok(Box::new(T::build(params, cfg)?))
            }),
            probe::<T::Params>,
        );
    }
}

/// A leaf that answers a question at once: Success when [`Condition::check`]
/// says true, else Failure; never Running, so it cannot restart by
/// accident. Registered as [`ConditionLeaf<T>`].
pub trait Condition<C>: Send + Sized + 'static {
    crate::leaf_spec! { declare }
    /// The answer this tick.
    fn check(&mut self, ctx: &mut Ctx<'_, C>) -> bool;
}

/// The leaf of a [`Condition`].
pub struct ConditionLeaf<T>(pub T);

fn answer<C, T: Condition<C>>(cond: &mut T, ctx: &mut Ctx<'_, C>) -> Status {
    if cond.check(ctx) {
        Status::Success
    } else {
        Status::Failure
    }
}

impl<C, T: Condition<C>> Leaf<C> for ConditionLeaf<T> {
    fn on_start(&mut self, ctx: &mut Ctx<'_, C>) -> Status {
        answer(&mut self.0, ctx)
    }
    fn on_running(&mut self, ctx: &mut Ctx<'_, C>) -> Status {
        answer(&mut self.0, ctx)
    }
}

impl<C: 'static, T: Condition<C>> LeafType<C> for ConditionLeaf<T> {
    crate::leaf_spec! { forward T }
    const CATEGORY: LeafCategory = LeafCategory::Condition;
    fn build(params: T::Params, cfg: &LeafConfig) -> Result<Self, BuildError> {
        Ok(ConditionLeaf(T::build(params, cfg)?))
    }
}
