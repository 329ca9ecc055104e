//! `[traces.NAME]` of a ROS 2 recording (SPEC §5.1), read into the ROS 2
//! reader's [`RosMapping`]. Only the shape is read here; whether the topics
//! and fields exist is the recording's question
//! ([`crate::trace::RosTrace`]), and whether their types fit the machine is
//! the evaluator's.

use toml::de::DeValue;

use super::{Key, ProjectError, Reader, Value, in_source_order, integer, number};
use crate::span::Span;
use crate::trace::{
    Conversion, FieldMap, FieldSource, Initial, RosMapping, SpannedText as Spanned,
};

pub(crate) const MAPPING_KEYS: [&str; 8] = [
    "path",
    "tick",
    "state",
    "max_age_ms",
    "msg_path",
    "inputs",
    "vars",
    "topic",
];

/// The keys of a field written as a table.
pub(crate) const FIELD_KEYS: [&str; 4] = ["field", "as", "initial", "max_age_ms"];

impl Reader<'_> {
    /// The mapping of trace `name`, whose table has `tick`; `path` is read
    /// by the caller.
    pub(super) fn ros_mapping(
        &self,
        name: &str,
        table: &toml::de::DeTable<'_>,
        whole: &Value<'_>,
    ) -> Result<RosMapping, ProjectError> {
        let mut tick = None;
        let mut state = None;
        let mut max_age_ms = None;
        let mut msg_path = Vec::new();
        let mut inputs = Vec::new();
        let mut vars = Vec::new();
        for (key, value) in in_source_order(table) {
            match key.get_ref().as_ref() {
                "path" => {}
                "topic" => {
                    return Err(self.error(
                        key.span(),
                        format!(
                            "trace `{name}` is a ROS 2 recording (it has `tick`): its topics are \
                             named in `tick`, `state`, `inputs` and `vars`, not `topic`"
                        ),
                    ));
                }
                "tick" => {
                    let text = self.non_empty_string(
                        value,
                        &format!("`tick` of trace `{name}`"),
                        "the topic with one message per trace element",
                    )?;
                    if text.contains('.') {
                        return Err(self.error(
                            value.span(),
                            format!(
                                "`tick` of trace `{name}` must be a topic, without a field: \
                                 found `{text}`; a topic name has no `.`"
                            ),
                        ));
                    }
                    tick = Some(Spanned {
                        value: text.to_owned(),
                        span: Span::from(value.span()),
                    });
                }
                "state" => state = Some(self.field_map(name, "state", key, value, false)?),
                "max_age_ms" => max_age_ms = Some(self.max_age_ms(value)?),
                "msg_path" => {
                    let DeValue::Array(items) = value.get_ref() else {
                        return Err(self.error(
                            value.span(),
                            format!(
                                "`msg_path` must be an array of folders, found {}",
                                self.found(value)
                            ),
                        ));
                    };
                    for item in items.iter() {
                        let text = self.non_empty_string(
                            item,
                            "an entry of `msg_path`",
                            "a folder holding `share/PACKAGE/msg/*.msg`",
                        )?;
                        msg_path.push(self.directory.join(text));
                    }
                }
                "inputs" => inputs = self.field_maps(name, "inputs", value)?,
                "vars" => vars = self.field_maps(name, "vars", value)?,
                _ => self.unknown_key(key, Some(&format!("trace `{name}`")), &MAPPING_KEYS),
            }
        }
        let missing = |key: &str, what: &str| {
            self.missing(
                whole.span(),
                format!("missing key `{key}` in trace `{name}` ({what})"),
            )
        };
        let tick = tick.ok_or_else(|| missing("tick", "the topic with one message per element"))?;
        let state =
            state.ok_or_else(|| missing("state", "the field that holds the machine's state"))?;
        Ok(RosMapping {
            tick,
            state,
            max_age_ms,
            msg_path,
            inputs,
            vars,
        })
    }

    /// `[traces.NAME.inputs]` or `.vars`: RSM name = field.
    fn field_maps(
        &self,
        name: &str,
        section: &str,
        value: &Value<'_>,
    ) -> Result<Vec<FieldMap>, ProjectError> {
        let table = self.table(value, &format!("`{section}` of trace `{name}`"))?;
        in_source_order(table)
            .map(|(key, value)| self.field_map(name, section, key, value, true))
            .collect()
    }

    /// One `NAME = "topic.field"`, `NAME = "stamp"` (when `stamp` is
    /// allowed) or `NAME = { field = "topic.field", as = "yaw" }`.
    fn field_map(
        &self,
        trace: &str,
        section: &str,
        key: &Key<'_>,
        value: &Value<'_>,
        stamp: bool,
    ) -> Result<FieldMap, ProjectError> {
        let name = key.get_ref().as_ref().to_owned();
        let what = if section == "state" {
            format!("`state` of trace `{trace}`")
        } else {
            format!("`{name}` in `{section}` of trace `{trace}`")
        };
        let mut initial = None;
        let mut max_age_ms = None;
        let (text, text_span, conversion) = match value.get_ref() {
            DeValue::String(_) => {
                let text = self.non_empty_string(value, &what, "a topic and a field")?;
                (text, value.span(), Conversion::Value)
            }
            DeValue::Table(table) => {
                let mut field = None;
                let mut conversion = Conversion::Value;
                for (entry_key, entry) in in_source_order(table) {
                    match entry_key.get_ref().as_ref() {
                        "field" => {
                            let text = self.non_empty_string(
                                entry,
                                &format!("`field` of {what}"),
                                "a topic and a field",
                            )?;
                            field = Some((text, entry.span()));
                        }
                        "as" => {
                            conversion = match entry.get_ref().as_str() {
                                Some("yaw") => Conversion::Yaw,
                                Some("seconds") => Conversion::Seconds,
                                Some("unix_seconds") => Conversion::UnixSeconds,
                                _ => {
                                    return Err(self.error(
                                        entry.span(),
                                        format!(
                                            "`as` of {what} must be \"yaw\" (the yaw of a quaternion), \
                                             \"seconds\" (a header stamp, since the recording's first \
                                             message) or \"unix_seconds\" (a header stamp, since the \
                                             Unix epoch), found {}",
                                            self.found(entry)
                                        ),
                                    ));
                                }
                            };
                        }
                        "initial" => {
                            initial = Some(Spanned {
                                value: self.initial(entry, &what)?,
                                span: Span::from(entry.span()),
                            });
                        }
                        "max_age_ms" => {
                            max_age_ms = Some((self.max_age_ms(entry)?, entry.span()));
                        }
                        _ => self.unknown_key(entry_key, Some(&what), &FIELD_KEYS),
                    }
                }
                let Some((text, span)) = field else {
                    return Err(
                        self.missing(value.span(), format!("missing key `field` in {what}"))
                    );
                };
                (text, span, conversion)
            }
            _ => {
                return Err(self.error(
                    value.span(),
                    format!(
                        "{what} must be a field (\"/topic.field\") or a table \
                         `{{ field = \"…\", as = \"yaw\" }}`, found {}",
                        self.found(value)
                    ),
                ));
            }
        };
        let span = Span::from(text_span.clone());
        if text == "stamp" {
            if !stamp || conversion != Conversion::Value {
                return Err(self.error(
                    text_span,
                    format!(
                        "{what} cannot be `stamp`, the tick's time: it must be a message field"
                    ),
                ));
            }
            if let Some(initial) = &initial {
                return Err(self.error(
                    initial.span.range(),
                    format!(
                        "{what} is `stamp`, the tick's time, which every element has: it takes no `initial`"
                    ),
                ));
            }
            if let Some((_, span)) = max_age_ms {
                return Err(self.error(
                    span,
                    format!(
                        "{what} is `stamp`, the tick's time, which is never old: it takes no `max_age_ms`"
                    ),
                ));
            }
            return Ok(FieldMap {
                name,
                source: FieldSource::Stamp,
                span,
                initial: None,
                max_age_ms: None,
            });
        }
        if !text.starts_with('/') {
            return Err(self.error(
                text_span,
                format!(
                    "{what} must start with a topic (`/…`), then `.` and the field, \
                     as in \"/odom.pose.pose.position\"{}; found \"{text}\"",
                    if stamp { ", or be \"stamp\"" } else { "" }
                ),
            ));
        }
        let (topic, path) = text.split_once('.').unwrap_or((text, ""));
        Ok(FieldMap {
            name,
            source: FieldSource::Field {
                topic: topic.to_owned(),
                path: path.to_owned(),
                conversion,
            },
            span,
            initial,
            max_age_ms: max_age_ms.map(|(ms, _)| ms),
        })
    }

    /// A `max_age_ms`, of a trace or of one field.
    fn max_age_ms(&self, value: &Value<'_>) -> Result<u64, ProjectError> {
        integer(value.get_ref())
            .filter(|&ms| ms > 0)
            .and_then(|ms| u64::try_from(ms).ok())
            .ok_or_else(|| {
                self.error(
                    value.span(),
                    format!(
                        "`max_age_ms` must be a positive integer (milliseconds), found {}",
                        self.found(value)
                    ),
                )
            })
    }

    /// An `initial` value: a number, a bool, a string (a state's name) or
    /// `[x, y]`; which of them the field takes is checked against the
    /// recording.
    fn initial(&self, value: &Value<'_>, what: &str) -> Result<Initial, ProjectError> {
        let finite = |value: &DeValue<'_>| number(value).filter(|n| n.is_finite());
        let initial = match value.get_ref() {
            DeValue::Boolean(b) => Some(Initial::Bool(*b)),
            DeValue::String(text) => Some(Initial::Str(text.to_string())),
            DeValue::Array(items) if items.len() == 2 => {
                match (finite(items[0].get_ref()), finite(items[1].get_ref())) {
                    (Some(x), Some(y)) => Some(Initial::Vec2([x, y])),
                    _ => None,
                }
            }
            other => finite(other).map(Initial::Num),
        };
        initial.ok_or_else(|| {
            self.error(
                value.span(),
                format!(
                    "`initial` of {what} must be a number, a bool, a state's name or `[x, y]` \
                     (the value before the topic's first message), found {}",
                    self.found(value)
                ),
            )
        })
    }
}
