//! Field paths into ROS 2 messages: `pose.pose.position.x`, `poses[2].pose`,
//! `data[0]`. [`parse_field_path`] reads one; [`MessageType::leaf`] checks
//! it against a type and says what it ends at, or what the type has instead.
//!
//! Paths name fields and indexes only: no slices, wildcards or filters.

use std::fmt;
use std::sync::Arc;

use super::definition::{Arity, Field, FieldType, MessageType};

/// One step of a field path.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Step {
    /// `.name` (or the first name).
    Field(String),
    /// `[i]`.
    Index(usize),
}

/// What a field path ends at.
#[derive(Clone, Debug, PartialEq)]
pub enum LeafKind {
    Bool,
    /// Any integer type, `byte` and `char` included.
    Integer,
    Float,
    /// `string` or `wstring`.
    String,
    Message(Arc<MessageType>),
    /// A whole array or sequence, not one element of it.
    Array,
}

/// A field path that does not fit a type: the step at fault (0-based, into
/// the path's steps) and what the type has there instead.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PathError {
    pub step: usize,
    pub message: String,
}

impl fmt::Display for PathError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for PathError {}

/// Reads a field path: names joined by `.`, each followed by any number of
/// `[i]` indexes.
pub fn parse_field_path(text: &str) -> Result<Vec<Step>, String> {
    let bytes = text.as_bytes();
    let mut steps = Vec::new();
    let mut i = 0;
    let mut expect_name = true;
    while i < bytes.len() || expect_name {
        let at = i + 1;
        if expect_name {
            let end = bytes[i..]
                .iter()
                .position(|b| !(b.is_ascii_alphanumeric() || *b == b'_'))
                .map_or(bytes.len(), |n| i + n);
            let name = &text[i..end];
            if name.is_empty() || !name.as_bytes()[0].is_ascii_alphabetic() {
                return Err(match text[i..].chars().next() {
                    None => format!("`{text}` ends where a field name should follow"),
                    Some(c) => {
                        format!("expected a field name at character {at} of `{text}`, found `{c}`")
                    }
                });
            }
            steps.push(Step::Field(name.to_owned()));
            i = end;
            expect_name = false;
            continue;
        }
        match bytes[i] {
            b'.' => {
                i += 1;
                expect_name = true;
            }
            b'[' => {
                let digits_end = bytes[i + 1..]
                    .iter()
                    .position(|b| !b.is_ascii_digit())
                    .map_or(bytes.len(), |n| i + 1 + n);
                let digits = &text[i + 1..digits_end];
                if digits.is_empty() || bytes.get(digits_end) != Some(&b']') {
                    return Err(format!(
                        "expected an index like `[0]` at character {at} of `{text}`"
                    ));
                }
                let index = digits
                    .parse::<usize>()
                    .map_err(|_| format!("index `{digits}` in `{text}` is too large"))?;
                steps.push(Step::Index(index));
                i = digits_end + 1;
            }
            _ => {
                let c = text[i..].chars().next().unwrap_or('?');
                return Err(format!(
                    "expected `.` or `[` at character {at} of `{text}`, found `{c}`"
                ));
            }
        }
    }
    Ok(steps)
}

impl MessageType {
    /// What `path` ends at in this type, or the step at which it leaves
    /// the type and what exists there instead.
    pub fn leaf(&self, path: &[Step]) -> Result<LeafKind, PathError> {
        walk(self, path).map(|end| end.kind())
    }
}

/// Where a path ends: a field (or this type itself) and whether the path
/// indexed into it.
struct End<'a> {
    /// `None` for the empty path (the type itself).
    field: Option<&'a Field>,
    root: &'a MessageType,
    /// Whether the last step indexed the field's elements.
    indexed: bool,
}

impl End<'_> {
    fn kind(&self) -> LeafKind {
        let Some(field) = self.field else {
            return LeafKind::Message(Arc::new(self.root.clone()));
        };
        if field.arity != Arity::Single && !self.indexed {
            return LeafKind::Array;
        }
        match &field.ty {
            FieldType::Bool => LeafKind::Bool,
            FieldType::Byte
            | FieldType::Char
            | FieldType::Int8
            | FieldType::Int16
            | FieldType::Int32
            | FieldType::Int64
            | FieldType::UInt8
            | FieldType::UInt16
            | FieldType::UInt32
            | FieldType::UInt64 => LeafKind::Integer,
            FieldType::Float32 | FieldType::Float64 => LeafKind::Float,
            FieldType::String { .. } | FieldType::WString { .. } => LeafKind::String,
            FieldType::Message(message) => LeafKind::Message(message.clone()),
        }
    }
}

/// Follows `path` from `root`, checking each step.
fn walk<'a>(root: &'a MessageType, path: &[Step]) -> Result<End<'a>, PathError> {
    let mut message = root;
    let mut end = End {
        field: None,
        root,
        indexed: false,
    };
    for (step, part) in path.iter().enumerate() {
        let error = |message: String| PathError { step, message };
        match part {
            Step::Field(name) => {
                if let Some(field) = end.field {
                    if field.arity != Arity::Single && !end.indexed {
                        return Err(error(format!(
                            "`{}` is {}; pick an element first (`{}[0].{name}`)",
                            field.name,
                            article(&field.describe_type()),
                            field.name
                        )));
                    }
                    match &field.ty {
                        FieldType::Message(nested) => message = nested,
                        _ => {
                            return Err(error(format!(
                                "`{}` is {}, not a message: it has no field `{name}`",
                                field.name,
                                article(&field.ty.describe())
                            )));
                        }
                    }
                }
                let Some(field) = message.fields.iter().find(|field| field.name == *name) else {
                    return Err(error(not_a_field(name, message)));
                };
                end.field = Some(field);
                end.indexed = false;
            }
            Step::Index(index) => {
                let Some(field) = end.field.filter(|_| !end.indexed) else {
                    let what = match end.field {
                        Some(field) => format!("an element of `{}`", field.name),
                        None => article(&message.name),
                    };
                    return Err(error(format!("{what} is not an array")));
                };
                match field.arity {
                    Arity::Single => {
                        return Err(error(format!(
                            "`{}` is {}, not an array",
                            field.name,
                            article(&field.describe_type())
                        )));
                    }
                    Arity::Array(length)
                    | Arity::Sequence {
                        bound: Some(length),
                    } if *index >= length => {
                        return Err(error(format!(
                            "`{}` is {}: index {index} is past its end",
                            field.name,
                            article(&field.describe_type())
                        )));
                    }
                    _ => {}
                }
                end.indexed = true;
            }
        }
    }
    Ok(end)
}

/// The message for a name that `message` does not have: its fields, the
/// closest first when one is close.
fn not_a_field(name: &str, message: &MessageType) -> String {
    if message.fields.is_empty() {
        return format!(
            "`{name}` is not a field of {}; it has no fields",
            message.name
        );
    }
    let closest = message
        .fields
        .iter()
        .map(|field| (edit_distance(name, &field.name), field.name.as_str()))
        .min_by_key(|(distance, _)| *distance)
        .filter(|(distance, candidate)| *distance <= (candidate.len().max(name.len()) / 3).max(1));
    const SHOWN: usize = 12;
    let mut listed: Vec<String> = message
        .fields
        .iter()
        .take(SHOWN)
        .map(|field| format!("`{}`", field.name))
        .collect();
    if message.fields.len() > SHOWN {
        listed.push(format!("and {} more", message.fields.len() - SHOWN));
    }
    let mut text = format!("`{name}` is not a field of {}", message.name);
    if let Some((_, candidate)) = closest {
        text.push_str(&format!(" (did you mean `{candidate}`?)"));
    }
    text.push_str("; it has ");
    text.push_str(&listed.join(", "));
    text
}

/// `a float64`, `an int32`.
fn article(type_name: &str) -> String {
    match type_name.as_bytes().first() {
        Some(b'a' | b'e' | b'i' | b'o') => format!("an {type_name}"),
        _ => format!("a {type_name}"),
    }
}

/// Levenshtein distance over chars (names are short).
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut previous: Vec<usize> = (0..=b.len()).collect();
    let mut current = vec![0; b.len() + 1];
    for (i, ca) in a.chars().enumerate() {
        current[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let substitution = previous[j] + usize::from(ca != *cb);
            current[j + 1] = substitution.min(previous[j + 1] + 1).min(current[j] + 1);
        }
        std::mem::swap(&mut previous, &mut current);
    }
    previous[b.len()]
}

#[cfg(test)]
mod tests {
    use expect_test::{Expect, expect};

    use super::super::definition::Definitions;
    use super::*;

    fn odometry() -> Arc<MessageType> {
        let mut definitions = Definitions::new();
        definitions
            .add_schema(
                "nav_msgs/msg/Odometry",
                "ros2msg",
                include_str!("testdata/nav_msgs_Odometry.ros2msg"),
            )
            .expect("reads");
        definitions
            .resolve("nav_msgs/msg/Odometry")
            .expect("resolves")
    }

    fn paths() -> Arc<MessageType> {
        let mut definitions = Definitions::new();
        definitions
            .add_schema(
                "nav_msgs/msg/Odometry",
                "ros2msg",
                include_str!("testdata/nav_msgs_Odometry.ros2msg"),
            )
            .expect("reads");
        definitions
            .add_msg(
                "srtr_test/msg/Paths",
                "geometry_msgs/Pose[] poses\nfloat64[3] triple\nint32[<=2] few\nstring[] names\nbool flag\nuint8 b\n",
            )
            .expect("reads");
        definitions
            .resolve("srtr_test/msg/Paths")
            .expect("resolves")
    }

    /// Parses and checks `text` against `ty`, printing the leaf kind or
    /// the error with its step.
    fn check(ty: &MessageType, text: &str, expect: Expect) {
        let actual = match parse_field_path(text) {
            Err(message) => format!("parse: {message}"),
            Ok(steps) => match ty.leaf(&steps) {
                Ok(LeafKind::Message(message)) => format!("message {}", message.name),
                Ok(kind) => format!("{kind:?}"),
                Err(error) => format!("step {}: {}", error.step, error.message),
            },
        };
        expect.assert_eq(&actual);
    }

    #[test]
    fn parses_paths() {
        assert_eq!(
            parse_field_path("poses[2].pose.position.x"),
            Ok(vec![
                Step::Field("poses".to_owned()),
                Step::Index(2),
                Step::Field("pose".to_owned()),
                Step::Field("position".to_owned()),
                Step::Field("x".to_owned()),
            ])
        );
        assert_eq!(
            parse_field_path("data"),
            Ok(vec![Step::Field("data".to_owned())])
        );
        assert_eq!(
            parse_field_path("data[0][12]"),
            Ok(vec![
                Step::Field("data".to_owned()),
                Step::Index(0),
                Step::Index(12)
            ])
        );
    }

    #[test]
    fn rejects_malformed_paths() {
        let cases = [
            ("", expect!["`` ends where a field name should follow"]),
            ("a.", expect!["`a.` ends where a field name should follow"]),
            (
                "a..b",
                expect!["expected a field name at character 3 of `a..b`, found `.`"],
            ),
            (
                ".a",
                expect!["expected a field name at character 1 of `.a`, found `.`"],
            ),
            (
                "a[",
                expect!["expected an index like `[0]` at character 2 of `a[`"],
            ),
            (
                "a[x]",
                expect!["expected an index like `[0]` at character 2 of `a[x]`"],
            ),
            (
                "a[-1]",
                expect!["expected an index like `[0]` at character 2 of `a[-1]`"],
            ),
            (
                "a b",
                expect!["expected `.` or `[` at character 2 of `a b`, found ` `"],
            ),
            (
                "[0]",
                expect!["expected a field name at character 1 of `[0]`, found `[`"],
            ),
            (
                "1a",
                expect!["expected a field name at character 1 of `1a`, found `1`"],
            ),
            (
                "a[99999999999999999999999]",
                expect![[
                    r#"index `99999999999999999999999` in `a[99999999999999999999999]` is too large"#
                ]],
            ),
            (
                "ä",
                expect!["expected a field name at character 1 of `ä`, found `ä`"],
            ),
        ];
        for (text, expect) in cases {
            expect.assert_eq(&parse_field_path(text).expect_err(text));
        }
    }

    #[test]
    fn leaves() {
        let odometry = odometry();
        check(&odometry, "pose.pose.position.x", expect!["Float"]);
        check(&odometry, "header.stamp.sec", expect!["Integer"]);
        check(&odometry, "header.frame_id", expect!["String"]);
        check(&odometry, "pose.covariance", expect!["Array"]);
        check(&odometry, "pose.covariance[35]", expect!["Float"]);
        check(
            &odometry,
            "twist.twist",
            expect!["message geometry_msgs/msg/Twist"],
        );
        let paths = paths();
        check(&paths, "poses[100].orientation.w", expect!["Float"]);
        check(
            &paths,
            "poses[1]",
            expect!["message geometry_msgs/msg/Pose"],
        );
        check(&paths, "few[1]", expect!["Integer"]);
        check(&paths, "names[0]", expect!["String"]);
        check(&paths, "flag", expect!["Bool"]);
        check(&paths, "b", expect!["Integer"]);
    }

    #[test]
    fn bad_paths_say_what_exists_instead() {
        let odometry = odometry();
        check(
            &odometry,
            "pose.pose.posiiton.x",
            expect![[
                r#"step 2: `posiiton` is not a field of geometry_msgs/msg/Pose (did you mean `position`?); it has `position`, `orientation`"#
            ]],
        );
        check(
            &odometry,
            "velocity",
            expect![[
                r#"step 0: `velocity` is not a field of nav_msgs/msg/Odometry; it has `header`, `child_frame_id`, `pose`, `twist`"#
            ]],
        );
        check(
            &odometry,
            "pose.pose.position.x.y",
            expect!["step 4: `x` is a float64, not a message: it has no field `y`"],
        );
        check(
            &odometry,
            "pose.pose.position.x[0]",
            expect!["step 4: `x` is a float64, not an array"],
        );
        check(
            &odometry,
            "pose.covariance[36]",
            expect!["step 2: `covariance` is a float64[36]: index 36 is past its end"],
        );
        check(
            &odometry,
            "pose.covariance[0][1]",
            expect!["step 3: an element of `covariance` is not an array"],
        );
        check(
            &odometry,
            "pose[0]",
            expect!["step 1: `pose` is a geometry_msgs/msg/PoseWithCovariance, not an array"],
        );
        let paths = paths();
        check(
            &paths,
            "poses.position",
            expect![[
                r#"step 1: `poses` is a geometry_msgs/msg/Pose[]; pick an element first (`poses[0].position`)"#
            ]],
        );
        check(
            &paths,
            "few[2]",
            expect!["step 1: `few` is an int32[<=2]: index 2 is past its end"],
        );
    }
}
