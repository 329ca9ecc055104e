//! A whole trace in memory: its elements in order of `t`, found by `t`.
//!
//! Readers ([`super::read_jsonl`], [`super::read_mcap`]) produce a
//! [`Trace`]; everything downstream asks it for elements by timestep and never
//! sees how they were stored. The API is kept small on purpose so that an
//! indexed, random-access reader can replace the `Vec` behind it. This module
//! reads no files and knows nothing of any machine: whether a recorded state
//! or input fits the machine is the evaluator's question.

use std::fmt;
use std::path::{Path, PathBuf};

use super::TraceElement;

/// The elements of one trace, strictly increasing in `t` (gaps allowed).
#[derive(Clone, Debug, PartialEq)]
pub struct Trace {
    /// The file the trace was read from, for messages.
    path: PathBuf,
    /// Sorted by `t`, no two with the same `t`.
    elements: Vec<TraceElement>,
}

impl Trace {
    /// A trace of `elements`, which must already be in strictly increasing
    /// order of `t`; the error names the first element out of order (by its
    /// 1-based position, as `line` cannot be known here).
    pub fn from_elements(
        path: impl Into<PathBuf>,
        elements: Vec<TraceElement>,
    ) -> Result<Trace, TraceError> {
        let path = path.into();
        for (index, pair) in elements.windows(2).enumerate() {
            if let Some(problem) = order_problem(pair[0].t, pair[1].t) {
                return Err(TraceError {
                    path,
                    line: None,
                    message: format!("element {}: {problem}", index + 2),
                });
            }
        }
        Ok(Trace { path, elements })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The number of elements.
    pub fn len(&self) -> usize {
        self.elements.len()
    }

    pub fn is_empty(&self) -> bool {
        self.elements.is_empty()
    }

    /// The element recorded at timestep `t`, if there is one.
    pub fn get(&self, t: u64) -> Option<&TraceElement> {
        self.elements
            .binary_search_by_key(&t, |element| element.t)
            .ok()
            .map(|index| &self.elements[index])
    }

    /// The elements in order of `t`.
    pub fn iter(&self) -> impl Iterator<Item = &TraceElement> + '_ {
        self.elements.iter()
    }

    /// The first and the last `t`, or `None` for an empty trace.
    pub fn t_range(&self) -> Option<(u64, u64)> {
        Some((self.elements.first()?.t, self.elements.last()?.t))
    }

    /// The range of `t` for messages: `t = 0..=8`, or `no elements`.
    pub fn range_text(&self) -> String {
        match self.t_range() {
            Some((first, last)) => format!("t = {first}..={last}"),
            None => "no elements".to_owned(),
        }
    }

    /// The timesteps present just below and just above `t` (both strictly),
    /// for saying "there is no t 6; t 5 and t 8 are" when `t` is missing.
    pub fn nearest(&self, t: u64) -> (Option<u64>, Option<u64>) {
        around(&self.elements, t, |element| element.t)
    }
}

/// What is wrong with `t` following `previous`, if anything. Shared by every
/// reader so that the message is the same whatever the format.
pub(crate) fn order_problem(previous: u64, t: u64) -> Option<String> {
    if t > previous {
        None
    } else if t == previous {
        Some(format!(
            "t {t} appears twice: timesteps must increase strictly"
        ))
    } else {
        Some(format!(
            "t {t} after t {previous}: timesteps must increase strictly"
        ))
    }
}

/// A trace that cannot be read: the file, the 1-based line (or record) when
/// the problem has one, and what is wrong.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TraceError {
    pub path: PathBuf,
    pub line: Option<usize>,
    pub message: String,
}

impl fmt::Display for TraceError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.line {
            Some(line) => write!(f, "{}:{line}: {}", self.path.display(), self.message),
            None => write!(f, "{}: {}", self.path.display(), self.message),
        }
    }
}

impl std::error::Error for TraceError {}

/// The keys just below and just above `t` (both strictly) in `sorted`,
/// which is in increasing order of `key`.
pub(super) fn around<T>(
    sorted: &[T],
    t: u64,
    key: impl Fn(&T) -> u64,
) -> (Option<u64>, Option<u64>) {
    let below = sorted.partition_point(|item| key(item) < t);
    let above = sorted.partition_point(|item| key(item) <= t);
    let before = below.checked_sub(1).and_then(|i| sorted.get(i)).map(&key);
    (before, sorted.get(above).map(&key))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn element(t: u64) -> TraceElement {
        TraceElement {
            t,
            state: "GOTO".to_owned(),
            inputs: Default::default(),
            vars: Default::default(),
            stamp: None,
        }
    }

    fn trace(ts: &[u64]) -> Trace {
        Trace::from_elements("run.jsonl", ts.iter().copied().map(element).collect())
            .expect("test timesteps increase")
    }

    #[test]
    fn finds_elements_by_t() {
        let trace = trace(&[0, 1, 5, 9]);
        assert_eq!(trace.len(), 4);
        assert!(!trace.is_empty());
        assert_eq!(trace.path(), Path::new("run.jsonl"));
        assert_eq!(trace.get(5).map(|e| e.t), Some(5));
        assert_eq!(trace.get(0).map(|e| e.t), Some(0));
        assert_eq!(trace.get(9).map(|e| e.t), Some(9));
        assert!(trace.get(4).is_none());
        assert!(trace.get(10).is_none());
        let ts: Vec<u64> = trace.iter().map(|e| e.t).collect();
        assert_eq!(ts, [0, 1, 5, 9]);
    }

    #[test]
    fn ranges_and_neighbours() {
        let trace = trace(&[2, 5, 9]);
        assert_eq!(trace.t_range(), Some((2, 9)));
        assert_eq!(trace.nearest(6), (Some(5), Some(9)));
        assert_eq!(trace.nearest(5), (Some(2), Some(9)));
        assert_eq!(trace.nearest(0), (None, Some(2)));
        assert_eq!(trace.nearest(2), (None, Some(5)));
        assert_eq!(trace.nearest(9), (Some(5), None));
        assert_eq!(trace.nearest(u64::MAX), (Some(9), None));
    }

    #[test]
    fn an_empty_trace_has_no_range() {
        let trace = trace(&[]);
        assert!(trace.is_empty());
        assert_eq!(trace.t_range(), None);
        assert_eq!(trace.nearest(3), (None, None));
        assert!(trace.get(0).is_none());
    }

    #[test]
    fn rejects_elements_out_of_order() {
        let error = Trace::from_elements("run.jsonl", vec![element(1), element(7), element(4)])
            .expect_err("7 then 4");
        assert_eq!(
            error.to_string(),
            "run.jsonl: element 3: t 4 after t 7: timesteps must increase strictly"
        );
        let error =
            Trace::from_elements("run.jsonl", vec![element(7), element(7)]).expect_err("7 twice");
        assert_eq!(
            error.to_string(),
            "run.jsonl: element 2: t 7 appears twice: timesteps must increase strictly"
        );
    }

    #[test]
    fn errors_name_the_line_when_there_is_one() {
        let error = TraceError {
            path: PathBuf::from("traces/run1.jsonl"),
            line: Some(12),
            message: "missing `t`".to_owned(),
        };
        assert_eq!(error.to_string(), "traces/run1.jsonl:12: missing `t`");
    }
}
