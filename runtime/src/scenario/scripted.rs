//! The scripted leaf that stands in for a matched leaf, and the registry
//! that builds it where a substitution matches.

use super::*;

/// Where a scripted leaf's write goes.
#[derive(Clone, Debug)]
pub(super) enum WriteTarget {
    /// Resolved at build time from one of the leaf's ports.
    Slot(u32, BbType),
    /// A blackboard key, resolved when first written (checked to exist
    /// before the run starts).
    Key(String),
}

/// A leaf that returns scripted statuses (see [`Script`]) and optionally
/// writes blackboard entries when it finishes.
pub struct ScriptedLeaf {
    script: Script,
    /// Ticks so far: over the run for a tape, per activation for `running_for`.
    n: u64,
    writes: Vec<(WriteTarget, Value)>,
}

impl ScriptedLeaf {
    fn new(sub: &Substitution, cfg: &LeafConfig) -> Result<ScriptedLeaf, BuildError> {
        let mut writes = Vec::new();
        for (k, v) in &sub.writes {
            let target = match cfg.ports.get(&k.value) {
                Some(p) => {
                    let Some(slot) = p.slot else {
                        return Err(BuildError::Port {
                            path: cfg.path.clone(),
                            port: k.value.clone(),
                            message: "is not bound to a blackboard entry".into(),
                        });
                    };
                    if convert(&p.ty, v).is_none() {
                        return Err(BuildError::Port {
                            path: cfg.path.clone(),
                            port: k.value.clone(),
                            message: format!("cannot hold {} (type {})", show(v), p.ty.name),
                        });
                    }
                    WriteTarget::Slot(slot, p.ty)
                }
                None => WriteTarget::Key(k.value.clone()),
            };
            writes.push((target, v.clone()));
        }
        Ok(ScriptedLeaf {
            script: sub.script.clone(),
            n: 0,
            writes,
        })
    }

    fn next(&mut self) -> Status {
        self.n += 1;
        match &self.script {
            Script::Tape(t) => {
                let i = (self.n as usize - 1).min(t.len() - 1);
                t[i]
            }
            Script::RunningFor { ticks, then } => {
                if self.n <= *ticks as u64 {
                    Status::Running
                } else {
                    *then
                }
            }
        }
    }

    fn finish<C>(&self, ctx: &mut Ctx<'_, C>, s: Status) -> Status {
        if s == Status::Running {
            return s;
        }
        for (target, v) in &self.writes {
            let (slot, ty) = match target {
                WriteTarget::Slot(slot, ty) => (*slot, *ty),
                WriteTarget::Key(k) => match ctx.bb.keys.iter().position(|x| x == k) {
                    Some(i) => (i as u32, ctx.bb.types[i]),
                    None => {
                        ctx.fail(format!("scenario write: no blackboard entry `{k}`"));
                        return Status::Failure;
                    }
                },
            };
            if !write_literal(ctx.bb, slot, &ty, v) {
                ctx.fail(format!(
                    "scenario write: {} does not convert to {}",
                    show(v),
                    ty.name
                ));
                return Status::Failure;
            }
        }
        s
    }
}

impl<C> Leaf<C> for ScriptedLeaf {
    fn on_start(&mut self, ctx: &mut Ctx<'_, C>) -> Status {
        if matches!(self.script, Script::RunningFor { .. }) {
            self.n = 0;
        }
        let s = self.next();
        self.finish(ctx, s)
    }

    fn on_running(&mut self, ctx: &mut Ctx<'_, C>) -> Status {
        let s = self.next();
        self.finish(ctx, s)
    }
}

pub(super) fn show(v: &Value) -> String {
    match v {
        Value::Bool(b) => b.to_string(),
        Value::Int(i) => i.to_string(),
        Value::Float(f) => f.to_string(),
        Value::Str(s) => format!("\"{s}\""),
    }
}

pub(super) fn convert(ty: &BbType, v: &Value) -> Option<Box<dyn std::any::Any + Send>> {
    (ty.from_literal?)(v)
}

/// Writes a literal into a slot through the slot type's literal conversion.
pub(super) fn write_literal(
    bb: &mut crate::leaf::Blackboard,
    slot: u32,
    ty: &BbType,
    v: &Value,
) -> bool {
    let Some(b) = convert(ty, v) else {
        return false;
    };
    let i = slot as usize;
    if i >= bb.slots.len() {
        return false;
    }
    bb.slots[i] = Some(b);
    if !bb.written_flag[i] {
        bb.written_flag[i] = true;
        bb.written.push(slot);
    }
    true
}

// --------------------------------------------------------- substitution

/// Per substitution, the paths of the leaves it replaced while the tree was built.
pub type Hits = Arc<Mutex<Vec<Vec<String>>>>;

pub(super) fn path_matches(pattern: &str, path: &str) -> bool {
    path == pattern
        || (path.ends_with(pattern) && path[..path.len() - pattern.len()].ends_with(" > "))
}

/// Wraps every factory of `base`: a leaf that a substitution matches is
/// built as a [`ScriptedLeaf`] (path matches win over leaf-type matches,
/// the first entry over later ones); any other leaf is built by `base`.
/// The second value records, per substitution, the paths it replaced.
pub fn substitute<C: 'static>(base: Registry<C>, subs: &[Substitution]) -> (Registry<C>, Hits) {
    let base = Arc::new(base);
    let subs: Arc<Vec<Substitution>> = Arc::new(subs.to_vec());
    let hits: Hits = Arc::new(Mutex::new(vec![Vec::new(); subs.len()]));
    let mut reg = Registry::new();
    for spec in base.specs() {
        let name = spec.type_name;
        let (base, subs, hits) = (base.clone(), subs.clone(), hits.clone());
        reg.register(
            spec.clone(),
            Box::new(move |cfg: &LeafConfig| {
                let by_path = subs.iter().position(
                    |s| matches!(&s.matcher, Matcher::Path(p) if path_matches(p, &cfg.path)),
                );
                let by_leaf = || {
                    subs.iter()
                        .position(|s| matches!(&s.matcher, Matcher::Leaf(t) if *t == cfg.type_name))
                };
                if let Some(i) = by_path.or_else(by_leaf) {
                    if let Ok(mut h) = hits.lock() {
                        h[i].push(cfg.path.clone());
                    }
                    return Ok(Box::new(ScriptedLeaf::new(&subs[i], cfg)?) as Box<dyn Leaf<C>>);
                }
                let factory = base.factory(name).ok_or_else(|| BuildError::Other {
                    path: cfg.path.clone(),
                    message: format!("leaf type `{name}` vanished from the registry"),
                })?;
                factory(cfg)
            }),
        );
    }
    (reg, hits)
}
