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

/// `--correct [NAME:]T=STATE` or `--correct [NAME]@SECONDS=STATE`.
#[derive(Clone, Debug, PartialEq)]
pub struct CorrectionSpec {
    pub trace: Option<String>,
    /// A timestep, or seconds since the recording's first message.
    pub at: At,
    pub expect: String,
}

impl FromStr for CorrectionSpec {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let expected = "expected `[TRACE:]T=STATE` or `[TRACE]@SECONDS=STATE`, e.g. `run1:5=KICK` \
                        or `game3@12.35=KICK`";
        let (left, state) = s
            .split_once('=')
            .ok_or_else(|| format!("{expected}; found no `=`"))?;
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
                expect: "KICK".into()
            })
        );
        assert_eq!(
            "7=GOTO".parse::<CorrectionSpec>(),
            Ok(CorrectionSpec {
                trace: None,
                at: At::Timestep(7),
                expect: "GOTO".into()
            })
        );
        assert_eq!(
            "game3@12.35=KICK".parse::<CorrectionSpec>(),
            Ok(CorrectionSpec {
                trace: Some("game3".into()),
                at: At::Time(12.35),
                expect: "KICK".into()
            })
        );
        assert_eq!(
            "@0.5=GOTO".parse::<CorrectionSpec>(),
            Ok(CorrectionSpec {
                trace: None,
                at: At::Time(0.5),
                expect: "GOTO".into()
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
    }
}
