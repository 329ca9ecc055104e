//! What `srtr trace info` says about a trace: its size, timesteps, states,
//! inputs and duration.

use std::collections::BTreeMap;

use super::{Trace, TraceElement, TraceValue};

/// A summary of one trace.
#[derive(Clone, Debug, PartialEq)]
pub struct Summary {
    pub elements: usize,
    /// First and last `t`.
    pub t_range: Option<(u64, u64)>,
    /// Timesteps missing between the first and the last (gaps are allowed).
    pub gaps: u64,
    /// Every state recorded, with how many elements are in it, by name.
    pub states: BTreeMap<String, usize>,
    /// Every input and var, with the kinds of values recorded for it.
    pub inputs: BTreeMap<String, Vec<&'static str>>,
    pub vars: BTreeMap<String, Vec<&'static str>>,
    /// First and last `stamp`, in seconds, when the elements have stamps.
    pub stamps: Option<(f64, f64)>,
}

impl Summary {
    pub fn of(trace: &Trace) -> Summary {
        let mut summary = Summary::empty();
        for element in trace.iter() {
            summary.add(element);
        }
        summary
    }

    /// The summary of no elements, for [`Summary::add`]ing them one at a
    /// time in order of `t` (a trace walked through its reader).
    pub fn empty() -> Summary {
        Summary {
            elements: 0,
            t_range: None,
            gaps: 0,
            states: BTreeMap::new(),
            inputs: BTreeMap::new(),
            vars: BTreeMap::new(),
            stamps: None,
        }
    }

    /// Adds `element`, which comes after every element added before.
    pub fn add(&mut self, element: &TraceElement) {
        *self.states.entry(element.state.clone()).or_default() += 1;
        for (slots, values) in [
            (&mut self.inputs, &element.inputs),
            (&mut self.vars, &element.vars),
        ] {
            for (name, value) in values {
                let kinds = slots.entry(name.clone()).or_default();
                let kind = kind(value);
                if !kinds.contains(&kind) {
                    kinds.push(kind);
                }
            }
        }
        if let Some(stamp) = element.stamp {
            self.stamps = Some(match self.stamps {
                None => (stamp, stamp),
                Some((lo, hi)) => (lo.min(stamp), hi.max(stamp)),
            });
        }
        self.elements += 1;
        let first = self.t_range.map_or(element.t, |(first, _)| first);
        self.t_range = Some((first, element.t));
        // In u128: `t` from 0 to u64::MAX spans 2^64 timesteps.
        let span = u128::from(element.t.saturating_sub(first)) + 1;
        self.gaps = u64::try_from(span.saturating_sub(self.elements as u128)).unwrap_or(u64::MAX);
    }
}

/// The RSM type a recorded value fits, or what it is.
fn kind(value: &TraceValue) -> &'static str {
    match value {
        TraceValue::Bool(_) => "bool",
        TraceValue::Num(_) => "num",
        TraceValue::Vec2(_) => "vec2",
        TraceValue::Other(_) => "other",
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    #[test]
    fn summarises_the_fig3_trace() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../samples/fig3/traces/run1.jsonl");
        let trace = crate::trace::read_jsonl(&path).expect("reads");
        let s = Summary::of(&trace);
        assert_eq!(s.elements, 9);
        assert_eq!(s.t_range, Some((0, 8)));
        assert_eq!(s.gaps, 0);
        assert_eq!(s.states.get("GOTO"), Some(&8));
        assert_eq!(s.states.get("START"), Some(&1));
        assert_eq!(s.inputs["ballLoc"], vec!["vec2"]);
        assert_eq!(s.vars["lastKick"], vec!["num"]);
        assert_eq!(s.stamps, Some((0.0, 8.0)));
    }

    #[test]
    fn the_gap_count_holds_for_t_up_to_u64_max() {
        let text = format!(
            "{{\"t\": 0, \"state\": \"A\"}}\n{{\"t\": {}, \"state\": \"A\"}}\n",
            u64::MAX
        );
        let trace = crate::trace::parse_jsonl(Path::new("wide.jsonl"), &text).expect("parses");
        let s = Summary::of(&trace);
        assert_eq!(s.t_range, Some((0, u64::MAX)));
        assert_eq!(s.gaps, u64::MAX - 1);
    }
}
