//! What the command line adds to a session: `--trace [NAME=]FILE` and
//! `--correct [TRACE:]T=STATE`, parsed.

use std::path::PathBuf;
use std::str::FromStr;

use crate::project::At;

/// `--trace [NAME=]FILE`, or the name of a project trace.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TraceSpec {
    pub name: Option<String>,
    pub file: PathBuf,
}

impl FromStr for TraceSpec {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        if s.is_empty() {
            return Err("expected `[NAME=]FILE`".into());
        }
        Ok(match s.split_once('=') {
            Some((name, file)) if is_name(name) && !file.is_empty() => TraceSpec {
                name: Some(name.to_owned()),
                file: PathBuf::from(file),
            },
            _ => TraceSpec {
                name: None,
                file: PathBuf::from(s),
            },
        })
    }
}

/// `--correct [NAME:]T=STATE` or `--correct [NAME]@SECONDS=STATE`, with
/// `!=` for "any state but STATE".
#[derive(Clone, Debug, PartialEq)]
pub struct CorrectionSpec {
    pub trace: Option<String>,
    /// A timestep, or seconds since the recording's first message.
    pub at: At,
    pub expect: String,
    /// `!=`: the machine should not return `expect` there.
    pub not: bool,
}

/// `--keep NAME[@FROM..TO]`: the timesteps of trace NAME from FROM to TO
/// (inclusive; either end may be left out), or all of them.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct KeepSpec {
    pub trace: String,
    pub from: Option<u64>,
    pub to: Option<u64>,
}

impl FromStr for KeepSpec {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let expected = "expected `NAME` or `NAME@FROM..TO` (timesteps, either end optional), \
                        e.g. `good1` or `good1@0..400`";
        let (trace, range) = match s.split_once('@') {
            Some((trace, range)) => (trace, Some(range)),
            None => (s, None),
        };
        if !is_trace_name(trace) {
            return Err(format!("{expected}; `{trace}` is not a trace name"));
        }
        let (from, to) = match range {
            None => (None, None),
            Some(range) => {
                let (from, to) = range
                    .split_once("..")
                    .ok_or_else(|| format!("{expected}; found no `..` in `{range}`"))?;
                let end = |text: &str| -> Result<Option<u64>, String> {
                    let text = text.trim();
                    if text.is_empty() {
                        return Ok(None);
                    }
                    text.parse::<u64>().map(Some).map_err(|_| {
                        format!("{expected}; `{text}` is not a non-negative integer timestep")
                    })
                };
                (end(from)?, end(to)?)
            }
        };
        if let (Some(from), Some(to)) = (from, to)
            && from > to
        {
            return Err(format!(
                "{expected}; the stretch {from}..{to} ends before it starts"
            ));
        }
        Ok(KeepSpec {
            trace: trace.to_owned(),
            from,
            to,
        })
    }
}

impl FromStr for CorrectionSpec {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let expected = "expected `[TRACE:]T=STATE` or `[TRACE]@SECONDS=STATE` (`!=` for any \
                        state but STATE), e.g. `run1:5=KICK`, `run1:9!=KICK` or `game3@12.35=KICK`";
        let (left, state) = s
            .split_once('=')
            .ok_or_else(|| format!("{expected}; found no `=`"))?;
        let (left, not) = match left.strip_suffix('!') {
            Some(left) => (left, true),
            None => (left, false),
        };
        let (trace, at) = if let Some((trace, seconds)) = left.rsplit_once('@') {
            let time = seconds
                .trim()
                .parse::<f64>()
                .ok()
                .filter(|s| s.is_finite() && *s >= 0.0)
                .ok_or_else(|| {
                    format!("{expected}; `{seconds}` is not a non-negative number of seconds")
                })?;
            ((!trace.is_empty()).then_some(trace), At::Time(time))
        } else {
            let (trace, t) = match left.rsplit_once(':') {
                Some((trace, t)) => (Some(trace), t),
                None => (None, left),
            };
            let t = t
                .trim()
                .parse::<u64>()
                .map_err(|_| format!("{expected}; `{t}` is not a non-negative integer timestep"))?;
            (trace, At::Timestep(t))
        };
        if let Some(trace) = trace
            && !is_trace_name(trace)
        {
            return Err(format!("{expected}; `{trace}` is not a trace name"));
        }
        let state = state.trim();
        if !is_name(state) {
            return Err(format!("{expected}; `{state}` is not a state name"));
        }
        Ok(CorrectionSpec {
            trace: trace.map(str::to_owned),
            at,
            expect: state.to_owned(),
            not,
        })
    }
}

/// A name `[traces]` accepts: letters, digits, `_`, `-` and `.`.
fn is_trace_name(s: &str) -> bool {
    !s.is_empty()
        && s.chars()
            .all(|c| c.is_alphanumeric() || matches!(c, '_' | '-' | '.'))
}

fn is_name(s: &str) -> bool {
    let mut chars = s.chars();
    chars
        .next()
        .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trace_specs() {
        assert_eq!(
            "run1=traces/a.jsonl".parse::<TraceSpec>(),
            Ok(TraceSpec {
                name: Some("run1".into()),
                file: "traces/a.jsonl".into()
            })
        );
        assert_eq!(
            "traces/a=b.jsonl".parse::<TraceSpec>(),
            Ok(TraceSpec {
                name: None,
                file: "traces/a=b.jsonl".into()
            })
        );
    }

    #[test]
    fn correction_specs() {
        assert_eq!(
            "run1:5=KICK".parse::<CorrectionSpec>(),
            Ok(CorrectionSpec {
                trace: Some("run1".into()),
                at: At::Timestep(5),
                expect: "KICK".into(),
                not: false
            })
        );
        assert_eq!(
            "7=GOTO".parse::<CorrectionSpec>(),
            Ok(CorrectionSpec {
                trace: None,
                at: At::Timestep(7),
                expect: "GOTO".into(),
                not: false
            })
        );
        assert_eq!(
            "game3@12.35=KICK".parse::<CorrectionSpec>(),
            Ok(CorrectionSpec {
                trace: Some("game3".into()),
                at: At::Time(12.35),
                expect: "KICK".into(),
                not: false
            })
        );
        assert_eq!(
            "@0.5=GOTO".parse::<CorrectionSpec>(),
            Ok(CorrectionSpec {
                trace: None,
                at: At::Time(0.5),
                expect: "GOTO".into(),
                not: false
            })
        );
        let error = "run1@soon=KICK"
            .parse::<CorrectionSpec>()
            .expect_err("bad time");
        assert!(
            error.contains("`soon` is not a non-negative number of seconds"),
            "{error}"
        );
        let error = "run1:x=KICK".parse::<CorrectionSpec>().expect_err("bad t");
        assert!(
            error.contains("`x` is not a non-negative integer timestep"),
            "{error}"
        );
        assert!("5".parse::<CorrectionSpec>().is_err());
        assert!("5=".parse::<CorrectionSpec>().is_err());
        assert_eq!(
            "run1:9!=KICK".parse::<CorrectionSpec>(),
            Ok(CorrectionSpec {
                trace: Some("run1".into()),
                at: At::Timestep(9),
                expect: "KICK".into(),
                not: true
            })
        );
        assert!("run1:9!=".parse::<CorrectionSpec>().is_err());
    }

    #[test]
    fn keep_specs() {
        let keep = |s: &str| s.parse::<KeepSpec>();
        assert_eq!(
            keep("good1"),
            Ok(KeepSpec {
                trace: "good1".into(),
                from: None,
                to: None
            })
        );
        assert_eq!(
            keep("good1@10..400"),
            Ok(KeepSpec {
                trace: "good1".into(),
                from: Some(10),
                to: Some(400)
            })
        );
        assert_eq!(
            keep("good1@..4").map(|k| (k.from, k.to)),
            Ok((None, Some(4)))
        );
        assert_eq!(
            keep("good1@4..").map(|k| (k.from, k.to)),
            Ok((Some(4), None))
        );
        let error = keep("good1@9..3").expect_err("backwards");
        assert!(error.contains("ends before it starts"), "{error}");
        let error = keep("good1@9").expect_err("no range");
        assert!(error.contains("no `..`"), "{error}");
        let error = keep("good 1").expect_err("bad name");
        assert!(error.contains("not a trace name"), "{error}");
        let error = keep("good1@a..3").expect_err("bad end");
        assert!(
            error.contains("`a` is not a non-negative integer"),
            "{error}"
        );
    }
}
