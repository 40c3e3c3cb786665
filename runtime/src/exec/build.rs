//! Building an [`ir::TreeSet`] into a runnable [`Tree`]: the node table,
//! the blackboard slots, the leaf instances, and the bonsai behaviours.

use std::collections::BTreeMap;

use bonsai_bt::{Behavior, BT};

use super::sched::{Inline, Map, Role, Sched};
use super::{Boundary, BoundaryKind, NodeMeta, Phase, Tree, FAIL_ACTION};
use crate::ir::{ControlKind, NodeDef, NodeKind, PortBinding, TreeSet};
use crate::leaf::{Blackboard, BuildError, Ctx, Leaf, LeafConfig, ResolvedPort, Status};
use crate::loader::path;
use crate::registry::{BbType, LeafCategory, PortDir, Registry};

/// Deeper trees are refused (the loader refuses them long before).
const MAX_DEPTH: usize = 1000;

/// Slack for comparing clock differences with durations (floating-point
/// time stamps such as `0.55 - 0.05`).
pub(crate) const TIME_EPS: f64 = 1e-9;

/// The built-in `wait` node: Running for `seconds` on the injected clock,
/// then Success. A leaf, so halting and the trace treat it like any other.
struct WaitLeaf {
    seconds: f64,
    started: f64,
}

impl WaitLeaf {
    fn check(&self, now: f64) -> Status {
        if now - self.started + TIME_EPS >= self.seconds {
            Status::Success
        } else {
            Status::Running
        }
    }
}

impl<C> Leaf<C> for WaitLeaf {
    fn on_start(&mut self, ctx: &mut Ctx<'_, C>) -> Status {
        self.started = ctx.now();
        self.check(ctx.now())
    }

    fn on_running(&mut self, ctx: &mut Ctx<'_, C>) -> Status {
        self.check(ctx.now())
    }
}

struct Builder<'r, C> {
    registry: &'r Registry<C>,
    nodes: Vec<NodeMeta>,
    defs: Vec<&'r NodeDef>,
    kids: Vec<Vec<u32>>,
    roles: Vec<Role>,
    boundaries: Vec<Boundary>,
    bts: Vec<Option<BT<u32, ()>>>,
    bt_root: Vec<u32>,
}

fn other(path: &str, message: impl Into<String>) -> BuildError {
    BuildError::Other {
        path: path.to_string(),
        message: message.into(),
    }
}

impl<'r, C> Builder<'r, C> {
    /// Numbers the nodes in preorder and checks their shape.
    fn walk(
        &mut self,
        def: &'r NodeDef,
        parent: Option<u32>,
        prefix: &str,
        depth: usize,
    ) -> Result<u32, BuildError> {
        let id = self.nodes.len() as u32;
        // Paths are built by the loader's rules, so diagnostics, scenarios
        // and traces name nodes alike.
        let path = format!("{prefix}{}", path::own_segment(def));
        if depth > MAX_DEPTH {
            return Err(other(
                &path,
                format!("nesting deeper than {MAX_DEPTH} levels"),
            ));
        }
        if self.nodes.len() >= (FAIL_ACTION - 1) as usize {
            return Err(other(&path, "too many nodes"));
        }
        let (kind, leaf_type, role) = match &def.kind {
            NodeKind::Control(c) => {
                check_shape(c, def.children.len(), &path)?;
                let role = match c {
                    ControlKind::Wait { .. } => Role::Leaf,
                    ControlKind::Parallel { .. }
                    | ControlKind::Timeout { .. }
                    | ControlKind::Retry { .. }
                    | ControlKind::Repeat { .. } => Role::Boundary(u32::MAX),
                    ControlKind::Inverter => Role::Derived(Map::Invert),
                    ControlKind::ForceSuccess => Role::Derived(Map::ForceSuccess),
                    ControlKind::ForceFailure => Role::Derived(Map::ForceFailure),
                    _ => Role::Derived(Map::Same),
                };
                (c.keyword(), None, role)
            }
            NodeKind::Leaf { type_name, .. } => {
                if !def.children.is_empty() {
                    return Err(other(&path, "a leaf has no children"));
                }
                let spec =
                    self.registry
                        .spec(type_name)
                        .ok_or_else(|| BuildError::UnknownLeaf {
                            path: path.clone(),
                            type_name: type_name.clone(),
                        })?;
                let kind = match spec.category {
                    LeafCategory::Action => "action",
                    LeafCategory::Condition => "condition",
                };
                (kind, Some(type_name.clone()), Role::Leaf)
            }
        };
        self.nodes.push(NodeMeta {
            id,
            parent,
            kind,
            leaf_type,
            name: def.name.clone(),
            path,
            loc: def.loc.clone(),
            end: id + 1,
            writes: Vec::new(),
        });
        self.defs.push(def);
        self.kids.push(Vec::new());
        self.roles.push(role);
        for (i, child) in def.children.iter().enumerate() {
            let seg = format!("{prefix}{} > ", path::ancestor_segment(def, i));
            let c = self.walk(child, Some(id), &seg, depth + 1)?;
            self.kids[id as usize].push(c);
        }
        self.nodes[id as usize].end = self.nodes.len() as u32;
        Ok(id)
    }

    /// The bonsai behaviour of node `id`; boundary nodes become actions
    /// with nested trees for their children.
    fn compile(&mut self, id: u32) -> Result<Behavior<u32>, BuildError> {
        let def = self.defs[id as usize];
        let kids = self.kids[id as usize].clone();
        let path = self.nodes[id as usize].path.clone();
        let kind = match &def.kind {
            NodeKind::Leaf { .. } => return Ok(Behavior::Action(id)),
            NodeKind::Control(c) => c,
        };
        let first = |v: &[u32]| v.first().copied().ok_or_else(|| other(&path, "no child"));
        if self.pure(id) {
            if let Some(inline) = inline_kind(kind) {
                // A guard of conditions finishes within its tick: evaluated
                // inline it needs no bonsai state (which a reactive parent
                // would re-create, allocating, every tick).
                self.roles[id as usize] = Role::Inline(inline);
                for &k in &kids {
                    self.compile(k)?;
                }
                return Ok(Behavior::Action(id));
            }
        }
        if let Role::Derived(m @ (Map::Invert | Map::ForceSuccess | Map::ForceFailure)) =
            self.roles[id as usize]
        {
            let child = self.compile(first(&kids)?)?;
            if matches!(child, Behavior::Action(_)) {
                // A decorator over an action keeps no state of its own.
                self.roles[id as usize] = Role::Inline(Inline::Map(m));
                return Ok(Behavior::Action(id));
            }
            return Ok(match m {
                Map::Invert => Behavior::Invert(Box::new(child)),
                Map::ForceSuccess => Behavior::AlwaysSucceed(Box::new(child)),
                _ => Behavior::Invert(Box::new(Behavior::AlwaysSucceed(Box::new(child)))),
            });
        }
        Ok(match kind {
            ControlKind::Wait { .. } => Behavior::Action(id),
            ControlKind::Sequence => Behavior::Sequence(self.compile_all(&kids, false)?),
            ControlKind::Fallback => Behavior::Select(self.compile_all(&kids, false)?),
            // A reactive node can finish while a child still runs (a
            // condition ahead of it failed): as the root of a nested tree
            // its finish is seen at once and what ran below it is halted
            // before its parent ticks anything else.
            ControlKind::ReactiveSequence => {
                let b = Behavior::Sequence(self.compile_all(&kids, true)?).memory(false);
                self.reactive(id, b)
            }
            ControlKind::ReactiveFallback => {
                let b = Behavior::Select(self.compile_all(&kids, true)?).memory(false);
                self.reactive(id, b)
            }
            ControlKind::Inverter => Behavior::Invert(Box::new(self.compile(first(&kids)?)?)),
            ControlKind::ForceSuccess => {
                Behavior::AlwaysSucceed(Box::new(self.compile(first(&kids)?)?))
            }
            ControlKind::ForceFailure => Behavior::Invert(Box::new(Behavior::AlwaysSucceed(
                Box::new(self.compile(first(&kids)?)?),
            ))),
            ControlKind::IfThenElse => {
                let c = self.compile(kids[0])?;
                let t = self.compile(kids[1])?;
                let e = match kids.get(2) {
                    Some(&k) => self.compile(k)?,
                    None => Behavior::Action(FAIL_ACTION),
                };
                Behavior::If(Box::new(c), Box::new(t), Box::new(e))
            }
            ControlKind::Subtree { .. } => self.compile(first(&kids)?)?,
            ControlKind::Parallel {
                success_threshold,
                failure_threshold,
            } => {
                let kind = BoundaryKind::Parallel {
                    success: *success_threshold as u32,
                    failure: *failure_threshold as u32,
                };
                self.boundary(id, kind, &kids)?
            }
            ControlKind::Timeout { seconds } => {
                self.boundary(id, BoundaryKind::Timeout { seconds: *seconds }, &kids)?
            }
            ControlKind::Retry { attempts } => self.boundary(
                id,
                BoundaryKind::Retry {
                    attempts: *attempts,
                },
                &kids,
            )?,
            ControlKind::Repeat { count } => {
                self.boundary(id, BoundaryKind::Repeat { count: *count }, &kids)?
            }
        })
    }

    /// Whether the subtree holds only condition leaves under kinds that
    /// keep no state across ticks once their children never run.
    fn pure(&self, id: u32) -> bool {
        match &self.defs[id as usize].kind {
            NodeKind::Leaf { type_name, .. } => self
                .registry
                .spec(type_name)
                .is_some_and(|s| s.category == LeafCategory::Condition),
            NodeKind::Control(c) => {
                inline_kind(c).is_some() && self.kids[id as usize].iter().all(|&k| self.pure(k))
            }
        }
    }

    fn compile_all(
        &mut self,
        kids: &[u32],
        reactive: bool,
    ) -> Result<Vec<Behavior<u32>>, BuildError> {
        let mut out = Vec::with_capacity(kids.len());
        for &k in kids {
            let b = self.compile(k)?;
            // A reactive node re-creates each child's bonsai state every
            // tick: a composite child would allocate and lose its progress.
            // Wrapped in a nested tree, it costs nothing and keeps its state.
            if reactive && !matches!(b, Behavior::Action(_)) {
                self.wrap(k, b);
                out.push(Behavior::Action(k));
            } else {
                out.push(b);
            }
        }
        Ok(out)
    }

    /// A compiled reactive node: wrapped as a nested tree, except at the
    /// root, which needs no wrapper (its finish halts everything).
    fn reactive(&mut self, id: u32, b: Behavior<u32>) -> Behavior<u32> {
        if id == 0 {
            return b;
        }
        self.wrap(id, b);
        Behavior::Action(id)
    }

    fn wrap(&mut self, id: u32, b: Behavior<u32>) {
        let first = self.bts.len() as u32;
        self.bts.push(Some(BT::new(b, ())));
        self.bt_root.push(id);
        self.roles[id as usize] = Role::Boundary(self.boundaries.len() as u32);
        self.boundaries
            .push(Boundary::new(BoundaryKind::Wrapper, first, 1));
    }

    fn boundary(
        &mut self,
        id: u32,
        kind: BoundaryKind,
        kids: &[u32],
    ) -> Result<Behavior<u32>, BuildError> {
        let mut trees = Vec::with_capacity(kids.len());
        for &k in kids {
            trees.push((k, self.compile(k)?));
        }
        let first = self.bts.len() as u32;
        for (k, b) in trees {
            self.bts.push(Some(BT::new(b, ())));
            self.bt_root.push(k);
        }
        self.roles[id as usize] = Role::Boundary(self.boundaries.len() as u32);
        self.boundaries
            .push(Boundary::new(kind, first, kids.len() as u32));
        Ok(Behavior::Action(id))
    }
}

/// The inline form of a kind that has one.
fn inline_kind(c: &ControlKind) -> Option<Inline> {
    Some(match c {
        ControlKind::Sequence | ControlKind::ReactiveSequence => Inline::Sequence,
        ControlKind::Fallback | ControlKind::ReactiveFallback => Inline::Fallback,
        ControlKind::IfThenElse => Inline::IfThenElse,
        ControlKind::Inverter => Inline::Map(Map::Invert),
        ControlKind::ForceSuccess => Inline::Map(Map::ForceSuccess),
        ControlKind::ForceFailure => Inline::Map(Map::ForceFailure),
        ControlKind::Subtree { .. } => Inline::Map(Map::Same),
        _ => return None,
    })
}

/// Child counts and parameters, checked again (the loader checks them
/// first) so a hand-built IR cannot make bonsai panic.
fn check_shape(c: &ControlKind, n: usize, path: &str) -> Result<(), BuildError> {
    let want = |ok: bool, what: &str| {
        if ok {
            Ok(())
        } else {
            Err(other(
                path,
                format!("`{}` takes {what}, found {n}", c.keyword()),
            ))
        }
    };
    match c {
        ControlKind::Sequence
        | ControlKind::ReactiveSequence
        | ControlKind::Fallback
        | ControlKind::ReactiveFallback => want(n >= 1, "at least one child"),
        ControlKind::Parallel {
            success_threshold,
            failure_threshold,
        } => {
            want(n >= 1, "at least one child")?;
            for (name, t) in [
                ("success_threshold", success_threshold),
                ("failure_threshold", failure_threshold),
            ] {
                if *t < 1 || *t > n {
                    return Err(BuildError::Param {
                        path: path.to_string(),
                        param: name.to_string(),
                        message: format!(
                            "must be between 1 and the number of children ({n}), got {t}"
                        ),
                    });
                }
            }
            Ok(())
        }
        ControlKind::Inverter
        | ControlKind::ForceSuccess
        | ControlKind::ForceFailure
        | ControlKind::Subtree { .. } => want(n == 1, "exactly one child"),
        ControlKind::Timeout { seconds } => {
            want(n == 1, "exactly one child")?;
            check_seconds(*seconds, path)
        }
        ControlKind::Retry { attempts } => {
            want(n == 1, "exactly one child")?;
            check_count("attempts", Some(*attempts), path)
        }
        ControlKind::Repeat { count } => {
            want(n == 1, "exactly one child")?;
            check_count("count", *count, path)
        }
        ControlKind::Wait { seconds } => {
            want(n == 0, "no children")?;
            check_seconds(*seconds, path)
        }
        ControlKind::IfThenElse => want(n == 2 || n == 3, "two or three children"),
    }
}

fn check_seconds(s: f64, path: &str) -> Result<(), BuildError> {
    if s.is_finite() && s >= 0.0 {
        Ok(())
    } else {
        Err(BuildError::Param {
            path: path.to_string(),
            param: "seconds".into(),
            message: format!("must be a finite number >= 0, got {s}"),
        })
    }
}

fn check_count(name: &str, v: Option<u32>, path: &str) -> Result<(), BuildError> {
    match v {
        Some(0) => Err(BuildError::Param {
            path: path.to_string(),
            param: name.into(),
            message: "must be at least 1".into(),
        }),
        _ => Ok(()),
    }
}

/// Every key a leaf port binds (explicitly or by the port's default key),
/// with its type and the first node path that declared it.
fn collect_keys<C>(
    registry: &Registry<C>,
    nodes: &mut [NodeMeta],
    defs: &[&NodeDef],
) -> Result<BTreeMap<String, (BbType, String)>, BuildError> {
    let mut keys: BTreeMap<String, (BbType, String)> = BTreeMap::new();
    for (meta, def) in nodes.iter_mut().zip(defs) {
        let NodeKind::Leaf {
            type_name, ports, ..
        } = &def.kind
        else {
            continue;
        };
        let Some(spec) = registry.spec(type_name) else {
            continue;
        };
        for name in ports.keys() {
            if !spec.ports.iter().any(|p| p.name == name) {
                return Err(BuildError::Port {
                    path: meta.path.clone(),
                    port: name.clone(),
                    message: format!("not declared by leaf type `{type_name}`"),
                });
            }
        }
        for p in &spec.ports {
            let key = match ports.get(p.name) {
                Some(PortBinding::Key(k)) => k.as_str(),
                Some(PortBinding::Literal(_)) => {
                    if p.dir != PortDir::In {
                        return Err(BuildError::Port {
                            path: meta.path.clone(),
                            port: p.name.into(),
                            message:
                                "an output port must be bound to a blackboard key, not a literal"
                                    .into(),
                        });
                    }
                    continue;
                }
                None => match p.default_key {
                    Some(k) => k,
                    None if p.required => {
                        return Err(BuildError::Port {
                            path: meta.path.clone(),
                            port: p.name.into(),
                            message: "required port is not bound".into(),
                        })
                    }
                    None => continue,
                },
            };
            match keys.get(key) {
                Some((ty, first)) if *ty != p.ty => {
                    return Err(BuildError::BlackboardConflict {
                        key: key.to_string(),
                        first_path: first.clone(),
                        first_type: ty.name.to_string(),
                        second_path: meta.path.clone(),
                        second_type: p.ty.name.to_string(),
                    })
                }
                Some(_) => {}
                None => {
                    keys.insert(key.to_string(), (p.ty, meta.path.clone()));
                }
            }
            if p.dir != PortDir::In && !meta.writes.iter().any(|w| w == key) {
                meta.writes.push(key.to_string());
            }
        }
    }
    Ok(keys)
}

impl<C> Tree<C> {
    /// Builds the set's main tree.
    pub fn build(set: &TreeSet, registry: &Registry<C>) -> Result<Tree<C>, BuildError> {
        Self::build_named(set, &set.main, registry)
    }

    /// Builds the tree `name` of the set (as if it were the main tree).
    pub fn build_named(
        set: &TreeSet,
        name: &str,
        registry: &Registry<C>,
    ) -> Result<Tree<C>, BuildError> {
        let def = set
            .trees
            .get(name)
            .ok_or_else(|| other(name, format!("no tree named `{name}` in the tree set")))?;
        let mut b = Builder {
            registry,
            nodes: Vec::new(),
            defs: Vec::new(),
            kids: Vec::new(),
            roles: Vec::new(),
            boundaries: Vec::new(),
            bts: Vec::new(),
            bt_root: Vec::new(),
        };
        b.walk(&def.root, None, &format!("{name} > "), 0)?;
        let root = b.compile(0)?;

        // Blackboard: one slot per key, in key order (so the trace's `bb`
        // objects come out sorted).
        let keys = collect_keys(registry, &mut b.nodes, &b.defs)?;
        let slot_of: BTreeMap<&str, u32> = keys
            .keys()
            .enumerate()
            .map(|(i, k)| (k.as_str(), i as u32))
            .collect();
        let n = b.nodes.len();
        let mut leaves: Vec<Option<Box<dyn Leaf<C>>>> = (0..n).map(|_| None).collect();
        for (id, def) in b.defs.iter().enumerate() {
            let meta = &b.nodes[id];
            match &def.kind {
                NodeKind::Control(ControlKind::Wait { seconds }) => {
                    leaves[id] = Some(Box::new(WaitLeaf {
                        seconds: *seconds,
                        started: 0.0,
                    }));
                }
                NodeKind::Control(_) => {}
                NodeKind::Leaf {
                    type_name,
                    params,
                    ports,
                } => {
                    let (Some(spec), Some(factory)) =
                        (registry.spec(type_name), registry.factory(type_name))
                    else {
                        return Err(BuildError::UnknownLeaf {
                            path: meta.path.clone(),
                            type_name: type_name.clone(),
                        });
                    };
                    let mut resolved = BTreeMap::new();
                    for p in &spec.ports {
                        let (slot, literal) = match ports.get(p.name) {
                            Some(PortBinding::Key(k)) => (slot_of.get(k.as_str()).copied(), None),
                            Some(PortBinding::Literal(v)) => (None, Some(v.clone())),
                            None => match p.default_key {
                                Some(k) => (slot_of.get(k).copied(), None),
                                None => continue,
                            },
                        };
                        resolved.insert(
                            p.name.to_string(),
                            ResolvedPort {
                                slot,
                                literal,
                                ty: p.ty,
                            },
                        );
                    }
                    let cfg = LeafConfig {
                        type_name: type_name.clone(),
                        path: meta.path.clone(),
                        params: params.clone(),
                        ports: resolved,
                    };
                    leaves[id] = Some(factory(&cfg)?);
                }
            }
        }
        let (key_names, key_types): (Vec<String>, Vec<BbType>) =
            keys.into_iter().map(|(k, (ty, _))| (k, ty)).unzip();
        let parent_ix = b
            .nodes
            .iter()
            .map(|m| m.parent.unwrap_or(u32::MAX))
            .collect();
        let nbts = b.bts.len();
        let mut kid_start = Vec::with_capacity(n + 1);
        let mut kid_list = Vec::with_capacity(n);
        for k in &b.kids {
            kid_start.push(kid_list.len() as u32);
            kid_list.extend_from_slice(k);
        }
        kid_start.push(kid_list.len() as u32);
        let mut sched = Sched::new(n);
        for (i, m) in b.nodes.iter().enumerate() {
            sched.starts_action[i] = b.roles[i] == Role::Leaf && m.kind != "condition";
        }
        Ok(Tree {
            kid_start,
            kid_list,
            main: name.to_string(),
            on_finish: def.on_finish,
            nodes: b.nodes,
            roles: b.roles,
            parent_ix,
            root_bt: Some(BT::new(root, ())),
            root_stale: false,
            bts: b.bts,
            bt_used: vec![false; nbts],
            bt_root: b.bt_root,
            boundaries: b.boundaries,
            leaves,
            sched,
            bb: Blackboard::with_slots(key_names, key_types),
            trace: None,
            probe: None,
            phase: Phase::Active,
            tree_hash: set.digest.clone(),
        })
    }
}
