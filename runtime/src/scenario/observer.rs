//! The trace sink that gathers what the checks need as the trace is
//! written.

use super::*;

/// What the engine needs from the trace, gathered as it is written.
#[derive(Debug, Default)]
pub(super) struct Observed {
    pub(super) visits: Vec<u64>,
    pub(super) halts: Vec<u64>,
    pub(super) bb: BTreeMap<String, serde_json::Value>,
    pub(super) ticks: u64,
    pub(super) last_t: f64,
    pub(super) root_status: Option<Status>,
    pub(super) end: Option<EndRecord>,
}

/// A trace sink that keeps [`Observed`] and forwards to an optional sink.
pub(super) struct Observer {
    pub(super) seen: Arc<Mutex<Observed>>,
    pub(super) inner: Option<Box<dyn TraceSink>>,
}

impl TraceSink for Observer {
    fn header(&mut self, header: &Header) -> std::io::Result<()> {
        if let Ok(mut o) = self.seen.lock() {
            o.visits = vec![0; header.nodes.len()];
            o.halts = vec![0; header.nodes.len()];
        }
        match &mut self.inner {
            Some(s) => s.header(header),
            None => Ok(()),
        }
    }

    fn tick(&mut self, tick: &TickView<'_>) -> std::io::Result<()> {
        if let Ok(mut o) = self.seen.lock() {
            for &(id, s) in tick.nodes {
                if let Some(v) = o.visits.get_mut(id as usize) {
                    *v += 1;
                }
                if id == 0 {
                    o.root_status = Some(s);
                }
            }
            for &id in tick.halted {
                if let Some(h) = o.halts.get_mut(id as usize) {
                    *h += 1;
                }
            }
            for (k, v) in tick.bb.iter() {
                o.bb.insert(k.to_string(), v);
            }
            o.ticks += 1;
            o.last_t = tick.t;
        }
        match &mut self.inner {
            Some(s) => s.tick(tick),
            None => Ok(()),
        }
    }

    fn end(&mut self, end: &EndRecord) -> std::io::Result<()> {
        if let Ok(mut o) = self.seen.lock() {
            o.end = Some(end.clone());
        }
        match &mut self.inner {
            Some(s) => s.end(end),
            None => Ok(()),
        }
    }
}
