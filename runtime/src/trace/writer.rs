//! Writing tick traces.
//!
//! The executor hands each finished tick to a [`TraceSink`] as a borrowed
//! [`TickView`] (no per-tick copies); [`JsonlWriter`] turns it into one
//! JSON line and flushes, so a killed run keeps every completed tick. The
//! tick line is formatted by hand (it is the hot path when tracing is on)
//! but byte for byte as `serde_json` writes a [`Record::Tick`]; a test
//! checks that.

use super::{EndRecord, Header, Record, TickRecord, TraceStatus};
use crate::leaf::{Blackboard, Status};
use std::io::{self, Write};
use std::sync::{Arc, Mutex};

/// Where the executor sends its trace. Implementations decide the medium
/// (a file, memory, a socket); the executor knows nothing of files.
pub trait TraceSink: Send {
    /// The first record, written once before the first tick.
    fn header(&mut self, header: &Header) -> io::Result<()>;
    /// One finished tick.
    fn tick(&mut self, tick: &TickView<'_>) -> io::Result<()>;
    /// The last record.
    fn end(&mut self, end: &EndRecord) -> io::Result<()>;
}

/// One finished tick, borrowed from the executor.
#[derive(Clone, Copy)]
pub struct TickView<'a> {
    /// Tick number, from 0.
    pub tick: u64,
    /// Time of the tick, seconds.
    pub t: f64,
    /// Every node visited, in id order, with its status at the end of the tick.
    pub nodes: &'a [(u32, Status)],
    /// Leaves halted during the tick, in the order they were halted.
    pub halted: &'a [u32],
    /// `(leaf, reason)` for leaves that failed this tick saying why.
    pub reasons: &'a [(u32, String)],
    /// Leaves halted during the tick and then ticked again in it (the halt
    /// came first; their status in `nodes` is the later visit's).
    pub restarted: &'a [u32],
    /// Blackboard entries written since the previous tick.
    pub bb: BbWrites<'a>,
    /// The tick probe's value (see [`TickRecord::robot`]).
    pub robot: Option<&'a serde_json::Value>,
}

impl TickView<'_> {
    /// An owned copy (for in-memory sinks and tests).
    pub fn to_record(&self) -> TickRecord {
        TickRecord {
            tick: self.tick,
            t: self.t,
            nodes: self
                .nodes
                .iter()
                .map(|&(id, s)| (id, TraceStatus::from(s)))
                .collect(),
            halted: self.halted.to_vec(),
            restarted: self.restarted.to_vec(),
            bb: self.bb.iter().map(|(k, v)| (k.to_string(), v)).collect(),
            reasons: self.reasons.to_vec(),
            robot: self.robot.cloned(),
        }
    }
}

/// The blackboard entries written in a tick, in key order.
#[derive(Clone, Copy)]
pub struct BbWrites<'a> {
    pub(crate) bb: &'a Blackboard,
    /// Sorted slot indices (slots are numbered in key order).
    pub(crate) slots: &'a [u32],
}

impl<'a> BbWrites<'a> {
    /// Number of entries written.
    pub fn len(&self) -> usize {
        self.slots.len()
    }

    /// Whether nothing was written.
    pub fn is_empty(&self) -> bool {
        self.slots.is_empty()
    }

    /// `(key, value as JSON)` for every entry written, in key order.
    pub fn iter(&self) -> impl Iterator<Item = (&'a str, serde_json::Value)> + 'a {
        let bb = self.bb;
        self.slots.iter().map(move |&s| {
            (
                bb.keys[s as usize].as_str(),
                bb.json(s).unwrap_or(serde_json::Value::Null),
            )
        })
    }
}

/// Writes a trace as JSON Lines to any [`Write`], flushing after each line.
///
/// Give it a `BufWriter<File>`: one `write` per tick, nothing lost on a crash
/// but the tick in progress.
pub struct JsonlWriter<W: Write> {
    out: W,
    /// The line being formatted, reused across ticks.
    line: Vec<u8>,
}

impl<W: Write> JsonlWriter<W> {
    pub fn new(out: W) -> Self {
        JsonlWriter {
            out,
            line: Vec::with_capacity(4096),
        }
    }

    /// The underlying writer.
    pub fn into_inner(self) -> W {
        self.out
    }

    /// The underlying writer, borrowed.
    pub fn get_ref(&self) -> &W {
        &self.out
    }

    fn write_record(&mut self, r: &Record) -> io::Result<()> {
        self.line.clear();
        serde_json::to_writer(&mut self.line, r).map_err(io::Error::other)?;
        self.line.push(b'\n');
        self.out.write_all(&self.line)?;
        self.out.flush()
    }
}

fn status_code(s: Status) -> &'static [u8] {
    match s {
        Status::Success => b"\"S\"",
        Status::Failure => b"\"F\"",
        Status::Running => b"\"R\"",
    }
}

/// Formats a tick line exactly as `serde_json::to_writer(&Record::Tick(..))`
/// followed by a newline.
pub fn format_tick(line: &mut Vec<u8>, v: &TickView<'_>) -> io::Result<()> {
    let mut num = itoa::Buffer::new();
    line.extend_from_slice(b"{\"type\":\"tick\",\"tick\":");
    line.extend_from_slice(num.format(v.tick).as_bytes());
    line.extend_from_slice(b",\"t\":");
    serde_json::to_writer(&mut *line, &v.t).map_err(io::Error::other)?;
    line.extend_from_slice(b",\"nodes\":[");
    for (i, &(id, s)) in v.nodes.iter().enumerate() {
        if i > 0 {
            line.push(b',');
        }
        line.push(b'[');
        line.extend_from_slice(num.format(id).as_bytes());
        line.push(b',');
        line.extend_from_slice(status_code(s));
        line.push(b']');
    }
    line.extend_from_slice(b"],\"halted\":[");
    push_ids(line, &mut num, v.halted);
    if !v.restarted.is_empty() {
        // Only when there are any: traces without restarts keep their bytes.
        line.extend_from_slice(b",\"restarted\":[");
        push_ids(line, &mut num, v.restarted);
    }
    line.extend_from_slice(b",\"bb\":{");
    for (i, (k, val)) in v.bb.iter().enumerate() {
        if i > 0 {
            line.push(b',');
        }
        serde_json::to_writer(&mut *line, k).map_err(io::Error::other)?;
        line.push(b':');
        serde_json::to_writer(&mut *line, &val).map_err(io::Error::other)?;
    }
    line.push(b'}');
    if !v.reasons.is_empty() {
        line.extend_from_slice(b",\"reasons\":[");
        for (i, (id, r)) in v.reasons.iter().enumerate() {
            if i > 0 {
                line.push(b',');
            }
            line.push(b'[');
            line.extend_from_slice(num.format(*id).as_bytes());
            line.push(b',');
            serde_json::to_writer(&mut *line, r).map_err(io::Error::other)?;
            line.push(b']');
        }
        line.push(b']');
    }
    if let Some(robot) = v.robot {
        line.extend_from_slice(b",\"robot\":");
        serde_json::to_writer(&mut *line, robot).map_err(io::Error::other)?;
    }
    line.extend_from_slice(b"}\n");
    Ok(())
}

/// `1,2,3]`: the ids, comma-separated, and the closing bracket.
#[inline]
fn push_ids(line: &mut Vec<u8>, num: &mut itoa::Buffer, ids: &[u32]) {
    for (i, &id) in ids.iter().enumerate() {
        if i > 0 {
            line.push(b',');
        }
        line.extend_from_slice(num.format(id).as_bytes());
    }
    line.push(b']');
}

impl<W: Write + Send> TraceSink for JsonlWriter<W> {
    fn header(&mut self, header: &Header) -> io::Result<()> {
        self.write_record(&Record::Header(header.clone()))
    }

    fn tick(&mut self, tick: &TickView<'_>) -> io::Result<()> {
        self.line.clear();
        format_tick(&mut self.line, tick)?;
        self.out.write_all(&self.line)?;
        self.out.flush()
    }

    fn end(&mut self, end: &EndRecord) -> io::Result<()> {
        self.write_record(&Record::End(end.clone()))
    }
}

/// A cloneable in-memory byte buffer: hand one clone to a [`JsonlWriter`]
/// given to the tree, keep another to read the trace back (tests, `canopy
/// test`, replay comparisons).
#[derive(Clone, Debug, Default)]
pub struct SharedBuffer(Arc<Mutex<Vec<u8>>>);

impl SharedBuffer {
    pub fn new() -> Self {
        Self::default()
    }

    /// A copy of everything written so far.
    pub fn contents(&self) -> Vec<u8> {
        match self.0.lock() {
            Ok(g) => g.clone(),
            Err(p) => p.into_inner().clone(),
        }
    }

    /// Everything written so far, as text (invalid UTF-8 replaced).
    pub fn text(&self) -> String {
        String::from_utf8_lossy(&self.contents()).into_owned()
    }
}

impl Write for SharedBuffer {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        let mut g = match self.0.lock() {
            Ok(g) => g,
            Err(p) => p.into_inner(),
        };
        g.extend_from_slice(buf);
        Ok(buf.len())
    }

    fn flush(&mut self) -> io::Result<()> {
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::registry::BbType;

    fn f64_type() -> BbType {
        crate::bb_type!(f64)
    }

    #[test]
    fn hand_formatted_tick_matches_serde() {
        let mut bb = Blackboard::with_slots(
            vec!["a \"quoted\" key".into(), "speed".into()],
            vec![f64_type(), f64_type()],
        );
        bb.write(1, 0.25f64);
        bb.write(0, -3.5f64);
        let mut slots = bb.written.clone();
        slots.sort_unstable();
        let nodes = [
            (0, Status::Running),
            (1, Status::Success),
            (7, Status::Failure),
        ];
        let reasons = [(7, "tag lost at 0.53 m \"x\"".to_string()), (9, "é".into())];
        let robot = serde_json::json!({"odom": [1.5, -0.25, 3.1], "cmd_by": 7});
        for (t, reasons, robot) in [
            (0.0, &reasons[..], None),
            (0.85, &[][..], Some(&robot)),
            (1e-7, &reasons[..1], None),
            (12345.678, &reasons[..], Some(&robot)),
        ] {
            let v = TickView {
                tick: 17,
                t,
                nodes: &nodes,
                halted: &[3, 4],
                reasons,
                restarted: &[],
                bb: BbWrites {
                    bb: &bb,
                    slots: &slots,
                },
                robot,
            };
            let mut line = Vec::new();
            format_tick(&mut line, &v).unwrap();
            let mut want = serde_json::to_vec(&Record::Tick(v.to_record())).unwrap();
            want.push(b'\n');
            assert_eq!(
                String::from_utf8(line).unwrap(),
                String::from_utf8(want).unwrap()
            );
        }
    }

    #[test]
    fn writer_flushes_every_line() {
        let buf = SharedBuffer::new();
        let mut w = JsonlWriter::new(io::BufWriter::new(buf.clone()));
        let bb = Blackboard::with_slots(vec![], vec![]);
        let v = TickView {
            tick: 0,
            t: 0.0,
            nodes: &[(0, Status::Running)],
            halted: &[],
            reasons: &[],
            restarted: &[],
            bb: BbWrites {
                bb: &bb,
                slots: &[],
            },
            robot: None,
        };
        w.tick(&v).unwrap();
        assert_eq!(
            buf.text(),
            "{\"type\":\"tick\",\"tick\":0,\"t\":0.0,\"nodes\":[[0,\"R\"]],\"halted\":[],\"bb\":{}}\n"
        );
    }
}
