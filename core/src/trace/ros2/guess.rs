//! `srtr trace map`: a first `[traces.NAME]` mapping of a recording for a
//! machine (SPEC §7), guessed by matching the words of each input's and
//! var's name to those of topic and field names, among the fields whose
//! type fits. Every guess says why it was made, so that the user can check
//! it; a slot with nothing that fits is left for the user to fill in.

use std::fmt::Write as _;
use std::sync::Arc;

use super::recording::{Recording, TopicSummary};
use super::{Arity, Definitions, FieldType, MessageType};
use crate::machine::{Machine, Slot};
use crate::trace::TraceError;
use crate::types::Type;

/// A field of some topic that could feed a slot.
#[derive(Clone, Debug)]
struct Candidate {
    topic: String,
    type_name: String,
    rate_hz: Option<f64>,
    /// After the topic: `pose.pose.position`; empty for the whole message.
    path: String,
    kind: Kind,
    /// The words of the topic and the path, found once: a message of
    /// many fields makes many candidates, each compared with every slot.
    words: Vec<String>,
    /// The path's parts.
    parts: Vec<String>,
    /// The topic's message type, to read a few values of a string field.
    ty: Arc<MessageType>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    Number,
    Bool,
    Text,
    /// A message with numeric `x` and `y`.
    Vec2,
    /// A quaternion.
    Quaternion,
}

/// How deep into nested messages fields are looked for.
const MAX_DEPTH: usize = 6;

/// The mapping text for `machine` and the recording at `bag` (shown as
/// `bag_text` in `path = …`), as trace `name`. `machine_text`, when there
/// is no srtr.toml yet, is the machine's path as the new one will say it:
/// the text then starts with its `machine = …` line.
pub fn guess_mapping(
    machine: &Machine,
    recording: &mut Recording,
    name: &str,
    bag_text: &str,
    machine_text: Option<&str>,
    roots: &[std::path::PathBuf],
) -> Result<String, TraceError> {
    let summaries = recording.summaries()?;
    let mut candidates = Vec::new();
    let mut unreadable = Vec::new();
    let mut undefined = Vec::new();
    for (topic, summary) in recording.topics().iter().zip(&summaries) {
        match topic_type(topic, roots) {
            TopicType::Resolved(ty) => {
                collect(&ty, &ty, summary, String::new(), 0, &mut candidates)
            }
            TopicType::Unreadable(error) => unreadable.push(format!("{} ({error})", topic.name)),
            TopicType::Undefined(missing) => {
                unreadable.push(format!("{} ({})", topic.name, topic.type_name));
                undefined.extend(missing);
            }
        }
    }
    let mut out = String::new();
    let _ = writeln!(
        out,
        "# A mapping of {bag_text} for machine `{}`, guessed by `srtr trace map`:",
        machine.name
    );
    let _ = writeln!(
        out,
        "# each line says why it was chosen. Check every one, then paste this into srtr.toml."
    );
    if !unreadable.is_empty() {
        let _ = writeln!(
            out,
            "# Topics whose message definitions were found nowhere or cannot be read (not mapped): {}",
            unreadable.join(", ")
        );
    }
    if !undefined.is_empty() {
        undefined.sort();
        undefined.dedup();
        for line in how_to_define(&undefined, roots).lines() {
            let _ = writeln!(out, "# {line}");
        }
    }
    if let Some(machine_text) = machine_text {
        let _ = writeln!(
            out,
            "machine = {}{}",
            toml_string(machine_text),
            comment("no srtr.toml yet: this one goes beside the machine")
        );
        let _ = writeln!(out);
    }
    let _ = writeln!(out, "[traces.{name}]");
    let _ = writeln!(out, "path = {}", toml_string(bag_text));
    let states: Vec<&str> = machine.states.iter().map(|s| s.name.as_str()).collect();
    let tick = tick_guess(recording, &candidates, &states);
    let chosen = assign(machine, &candidates);
    match tick {
        Some((index, why)) => {
            let candidate = &candidates[index];
            let _ = writeln!(
                out,
                "tick = {}{}",
                toml_string(&candidate.topic),
                comment(&format!(
                    "one element per message ({}{})",
                    candidate.type_name,
                    rate(candidate.rate_hz)
                ))
            );
            let _ = writeln!(
                out,
                "state = {}{}",
                toml_string(&field_text(candidate)),
                comment(&format!("the state's name: {why}"))
            );
        }
        None => {
            let why = if candidates.iter().any(|c| c.kind == Kind::Text) {
                format!(
                    "no string field of the recording holds a state name ({})",
                    states.join(", ")
                )
            } else {
                "the recording has no string field".to_owned()
            };
            let _ = writeln!(
                out,
                "# tick = \"/…\"            # {why}: the topic the machine's state is published on"
            );
            let _ = writeln!(out, "# state = \"/….data\"");
        }
    }
    let _ = writeln!(
        out,
        "# max_age_ms = 200          # optional: older samples make an element incomplete"
    );
    for (section, slots) in [("inputs", &machine.inputs), ("vars", &machine.vars)] {
        if slots.is_empty() {
            continue;
        }
        let _ = writeln!(out, "\n[traces.{name}.{section}]");
        for slot in slots.iter() {
            let choice = chosen
                .iter()
                .find(|(s, _)| s.name == slot.name)
                .map(|(_, c)| c);
            let _ = writeln!(out, "{}", slot_line(slot, &candidates, choice));
        }
    }
    Ok(out)
}

/// A topic's message type, as far as its definitions can be found.
enum TopicType {
    Resolved(Arc<MessageType>),
    /// A definition was found but cannot be read or resolved.
    Unreadable(super::DefinitionError),
    /// These types are defined neither in the recording nor in `.msg`
    /// files under the roots.
    Undefined(Vec<String>),
}

/// `topic`'s type from the recording's definition, else from `.msg` files
/// under `roots` (install prefixes, a project's `msg_path`).
fn topic_type(topic: &super::Topic, roots: &[std::path::PathBuf]) -> TopicType {
    let mut definitions = Definitions::new();
    let added = match topic.definition.as_deref() {
        Some((encoding, text)) => definitions
            .add_schema(&topic.type_name, encoding, text)
            .is_ok(),
        None => false,
    };
    if !added {
        let _ = definitions.want(&topic.type_name);
    }
    if !definitions.missing().is_empty() {
        definitions.load_from_roots(roots);
    }
    match definitions.resolve(&topic.type_name) {
        Ok(ty) => TopicType::Resolved(ty),
        Err(error) if definitions.missing().is_empty() => TopicType::Unreadable(error),
        Err(_) => TopicType::Undefined(definitions.missing()),
    }
}

/// The message types of `recording`'s topics that are defined neither in
/// the recording (a `.db3` of Humble or older has no definitions) nor in
/// `.msg` files under `roots`, sorted, each once. Each type is looked up
/// once, however many topics carry it.
pub fn undefined_types(recording: &Recording, roots: &[std::path::PathBuf]) -> Vec<String> {
    let mut seen = std::collections::HashSet::new();
    let mut undefined: Vec<String> = recording
        .topics()
        .iter()
        .filter(|topic| seen.insert(topic.type_name.as_str()))
        .filter_map(|topic| match topic_type(topic, roots) {
            TopicType::Undefined(missing) => Some(missing),
            _ => None,
        })
        .flatten()
        .collect();
    undefined.sort();
    undefined.dedup();
    undefined
}

/// What to do when `types` are defined nowhere that srtr looked: one or
/// more lines of plain text, for `trace map` and `trace info`.
pub fn how_to_define(types: &[String], roots: &[std::path::PathBuf]) -> String {
    let mut packages: Vec<&str> = types.iter().filter_map(|t| t.split('/').next()).collect();
    packages.sort_unstable();
    packages.dedup();
    let looked = if roots.is_empty() {
        "AMENT_PREFIX_PATH names no folder, nor does a `msg_path`".to_owned()
    } else {
        let shown: Vec<String> = roots.iter().map(|r| r.display().to_string()).collect();
        format!("not under {}", shown.join(", "))
    };
    format!(
        "No definition of {} was found: not in the recording (a `.db3` of Humble or older \
         carries none), and {looked}.\n\
         Source the ROS 2 workspace that installs {} (`source /opt/ros/$ROS_DISTRO/setup.bash`, \
         or your workspace's `install/setup.bash`) so that AMENT_PREFIX_PATH names it,\n\
         or add its install folder to the trace's mapping in srtr.toml: \
         `msg_path = [\"../ros_ws/install\"]` (`.msg` files under `share/PKG/msg/`); then run this again.",
        types.join(", "),
        packages.join(", ")
    )
}

/// How many messages of each string field [`tick_guess`] reads.
const TICK_SAMPLES: usize = 32;

/// How many string fields [`tick_guess`] reads values of: those whose
/// names say `state` or `mode` first, then the others in topic order.
/// Finding a topic's messages can cost a pass over a `.db3`'s whole
/// `messages` table (it has no index by topic), so a recording of 40,000
/// string topics is not read 40,000 times.
const TICK_PROBES: usize = 32;

/// The tick and the state: the string field whose values are most often
/// one of the machine's state names, read from up to [`TICK_SAMPLES`]
/// messages spread over its topic, of up to [`TICK_PROBES`] fields (then
/// the field whose name says `state`, then the shallowest, then the first). A field none of whose
/// values is a state name is not the state, whatever its name; `None` when
/// there is no such field. Its index and why.
fn tick_guess(
    recording: &mut Recording,
    candidates: &[Candidate],
    states: &[&str],
) -> Option<(usize, String)> {
    let says =
        |candidate: &Candidate, word: &str| candidate.words.iter().any(|w| similar_word(word, w));
    let mut probed: Vec<usize> = (0..candidates.len())
        .filter(|&i| candidates[i].kind == Kind::Text)
        .collect();
    // Stable: topic order within each group.
    probed.sort_by_key(|&i| !(says(&candidates[i], "state") || says(&candidates[i], "mode")));
    probed.truncate(TICK_PROBES);
    let mut best: Option<(usize, (usize, usize), bool)> = None;
    for index in probed {
        let candidate = &candidates[index];
        let Some((named, read)) = state_names(recording, candidate, states) else {
            continue;
        };
        if named == 0 {
            continue;
        }
        let says_state = says(candidate, "state");
        // More of its values state names (as a share of those read), then
        // a name that says `state`, then the shallower field.
        let better = match &best {
            None => true,
            Some((b, (b_named, b_read), b_says)) => {
                let (ours, theirs) = (named * b_read, b_named * read);
                ours > theirs
                    || (ours == theirs && says_state && !b_says)
                    || (ours == theirs
                        && says_state == *b_says
                        && candidate.parts.len() < candidates[*b].parts.len())
            }
        };
        if better {
            best = Some((index, (named, read), says_state));
        }
    }
    let (index, (named, read), _) = best?;
    let of = if named == read {
        format!("all {read} of the messages read hold one")
    } else {
        format!("{named} of the {read} messages read hold one")
    };
    Some((index, format!("{of} of {}", states.join(", "))))
}

/// How many of the messages read of `candidate`'s topic hold one of
/// `states` at its path, and how many were read; `None` when none can be.
fn state_names(
    recording: &mut Recording,
    candidate: &Candidate,
    states: &[&str],
) -> Option<(usize, usize)> {
    let topic = recording.topic(&candidate.topic)?;
    let messages = recording.messages(topic).ok()?;
    if messages.is_empty() {
        return None;
    }
    let steps = if candidate.path.is_empty() {
        Vec::new()
    } else {
        super::parse_field_path(&candidate.path).ok()?
    };
    let extractor = super::Extractor::new(&candidate.ty, &[steps]).ok()?;
    let step = messages.len().div_ceil(TICK_SAMPLES).max(1);
    let (mut named, mut read) = (0, 0);
    for message in messages.iter().step_by(step) {
        let Ok(data) = recording.data(&candidate.topic, message) else {
            continue;
        };
        let Ok(values) = extractor.extract(data) else {
            continue;
        };
        read += 1;
        if let Some(Some(super::Scalar::Str(text))) = values.first()
            && states.contains(&text.as_str())
        {
            named += 1;
        }
    }
    (read > 0).then_some((named, read))
}

/// What a slot is mapped to: `stamp`, a candidate (its index, why), or
/// nothing.
#[derive(Clone, Debug)]
enum Choice {
    Stamp,
    Field(usize, String),
    Nothing,
}

/// A choice for every input and var, each field used at most once: the
/// slot with the best match takes its field first.
fn assign<'m>(machine: &'m Machine, candidates: &[Candidate]) -> Vec<(&'m Slot, Choice)> {
    let slots: Vec<&Slot> = machine.inputs.iter().chain(&machine.vars).collect();
    let mut chosen: Vec<Option<Choice>> = vec![None; slots.len()];
    let mut used: Vec<usize> = Vec::new();
    for (i, slot) in slots.iter().enumerate() {
        if is_time(slot) {
            chosen[i] = Some(Choice::Stamp);
        }
    }
    while let Some((i, found)) = slots
        .iter()
        .enumerate()
        .filter(|(i, _)| chosen[*i].is_none())
        .map(|(i, slot)| (i, match_slot(slot, candidates, &used)))
        .max_by_key(|(i, found)| (found.as_ref().map(|f| f.2), std::cmp::Reverse(*i)))
    {
        chosen[i] = Some(match found {
            Some((index, why, _)) => {
                used.push(index);
                Choice::Field(index, why)
            }
            None => Choice::Nothing,
        });
    }
    slots
        .into_iter()
        .zip(chosen)
        .map(|(slot, choice)| (slot, choice.unwrap_or(Choice::Nothing)))
        .collect()
}

/// Whether a `num` slot is the tick's time by its name alone (`time`,
/// `stamp`, `now`, `clock`; not `timeInKick`).
fn is_time(slot: &Slot) -> bool {
    slot.ty == Type::Num
        && words(&slot.name)
            .iter()
            .all(|w| matches!(w.as_str(), "time" | "stamp" | "clock" | "now" | "t"))
}

/// The best unused candidate for `slot`: its index, why, and how many
/// words the names share.
fn match_slot(
    slot: &Slot,
    candidates: &[Candidate],
    used: &[usize],
) -> Option<(usize, String, usize)> {
    let words = words(&slot.name);
    let angle = words.iter().any(|w| {
        matches!(
            w.as_str(),
            "ang" | "angle" | "yaw" | "heading" | "theta" | "orientation"
        )
    });
    let kinds: &[Kind] = match slot.ty {
        Type::Vec2 => &[Kind::Vec2],
        Type::Bool => &[Kind::Bool],
        _ if angle => &[Kind::Quaternion, Kind::Number],
        _ => &[Kind::Number],
    };
    let word_refs: Vec<&str> = words.iter().map(String::as_str).collect();
    best(
        candidates,
        &word_refs,
        kinds,
        &["header", "covariance", "stamp"],
        used,
    )
}

/// The line of one input or var.
fn slot_line(slot: &Slot, candidates: &[Candidate], choice: Option<&Choice>) -> String {
    let key = toml_key(&slot.name);
    match choice.unwrap_or(&Choice::Nothing) {
        Choice::Stamp => format!(
            "{key} = \"stamp\"{}",
            comment("the tick's time, s since the recording's start (the name says time)")
        ),
        Choice::Field(index, why) if candidates[*index].kind == Kind::Quaternion => {
            let candidate = &candidates[*index];
            format!(
                "{key} = {{ field = {}, as = \"yaw\" }}{}",
                toml_string(&field_text(candidate)),
                comment(&format!(
                    "the yaw of a quaternion ({}{}); {why}",
                    candidate.type_name,
                    rate(candidate.rate_hz)
                ))
            )
        }
        Choice::Field(index, why) => {
            let candidate = &candidates[*index];
            format!(
                "{key} = {}{}",
                toml_string(&field_text(candidate)),
                comment(&format!(
                    "{} ({}{}); {why}",
                    kind_noun(candidate.kind),
                    candidate.type_name,
                    rate(candidate.rate_hz)
                ))
            )
        }
        Choice::Nothing => format!(
            "# {key} = \"/topic.field\"{}",
            comment(&format!(
                "no field of the recording fits this {}{}: set it by hand",
                slot.ty,
                if slot.ty == Type::Vec2 {
                    " (a message with numeric x and y)"
                } else {
                    ""
                }
            ))
        ),
    }
}

/// The best candidate of one of `kinds` for `wanted` words: the most words
/// shared, then the shallowest field, then the first topic. `None` when no
/// candidate shares a word, unless exactly one candidate fits at all.
fn best(
    candidates: &[Candidate],
    wanted: &[&str],
    kinds: &[Kind],
    avoid: &[&str],
    used: &[usize],
) -> Option<(usize, String, usize)> {
    let fitting: Vec<(usize, &Candidate)> = candidates
        .iter()
        .enumerate()
        .filter(|(i, c)| kinds.contains(&c.kind) && !used.contains(i))
        .filter(|(_, c)| !avoid.iter().any(|a| c.parts.iter().any(|p| p == a)))
        .collect();
    let rank = |c: &Candidate| kinds.iter().position(|k| *k == c.kind);
    let mut best: Option<(usize, &Candidate, Vec<&str>)> = None;
    for &(index, c) in &fitting {
        let shared: Vec<&str> = wanted
            .iter()
            .copied()
            .filter(|w| c.words.iter().any(|h| similar_word(w, h)))
            .collect();
        if shared.is_empty() {
            continue;
        }
        let better = match &best {
            None => true,
            Some((_, b, b_shared)) => {
                shared.len() > b_shared.len()
                    || (shared.len() == b_shared.len() && rank(c) < rank(b))
                    || (shared.len() == b_shared.len()
                        && c.kind == b.kind
                        && c.parts.len() < b.parts.len())
            }
        };
        if better {
            best = Some((index, c, shared));
        }
    }
    match best {
        Some((index, _, shared)) => {
            let quoted: Vec<String> = shared.iter().map(|w| format!("`{w}`")).collect();
            let score = shared.len();
            Some((
                index,
                format!("the names share {}", quoted.join(", ")),
                score,
            ))
        }
        None if fitting.len() == 1 => {
            Some((fitting[0].0, "the only field of this type".to_owned(), 0))
        }
        None => None,
    }
}

fn similar_word(a: &str, b: &str) -> bool {
    a == b
        || (a.len() >= 3 && b.starts_with(a))
        || (b.len() >= 3 && a.starts_with(b))
        || matches!(
            (a, b),
            ("loc" | "location" | "pos", "position" | "pose" | "point")
                | ("position" | "pose" | "point", "loc" | "location" | "pos")
                | ("ang" | "angle" | "heading" | "theta", "orientation" | "yaw")
                | ("orientation" | "yaw", "ang" | "angle" | "heading" | "theta")
                | ("robot", "odom" | "base")
                | ("odom" | "base", "robot")
        )
}

/// The lowercase words of a name: `ballLoc` → ball, loc;
/// `/vision/ball.point` → vision, ball, point.
fn words(name: &str) -> Vec<String> {
    let mut words = Vec::new();
    let mut current = String::new();
    let mut previous_lower = false;
    for c in name.chars() {
        if c.is_alphanumeric() {
            if c.is_uppercase() && previous_lower && !current.is_empty() {
                words.push(std::mem::take(&mut current));
            }
            previous_lower = c.is_lowercase() || c.is_ascii_digit();
            current.extend(c.to_lowercase());
        } else {
            if !current.is_empty() {
                words.push(std::mem::take(&mut current));
            }
            previous_lower = false;
        }
    }
    if !current.is_empty() {
        words.push(current);
    }
    words
}

/// Every field of `ty` (below `prefix` of the topic's type `root`) that
/// could feed a slot.
fn collect(
    root: &Arc<MessageType>,
    ty: &Arc<MessageType>,
    summary: &TopicSummary,
    prefix: String,
    depth: usize,
    out: &mut Vec<Candidate>,
) {
    let candidate = |path: String, kind: Kind| Candidate {
        topic: summary.name.clone(),
        type_name: summary.type_name.clone(),
        rate_hz: summary.rate_hz,
        words: words(&format!("{} {path}", summary.name)),
        parts: path.split('.').map(str::to_owned).collect(),
        path,
        kind,
        ty: Arc::clone(root),
    };
    let numeric = |name: &str| {
        ty.fields
            .iter()
            .any(|f| f.name == name && f.arity == Arity::Single && is_number(&f.ty))
    };
    if numeric("x") && numeric("y") {
        if numeric("z") && numeric("w") && ty.fields.len() == 4 {
            out.push(candidate(prefix.clone(), Kind::Quaternion));
        } else {
            out.push(candidate(prefix.clone(), Kind::Vec2));
        }
    }
    if depth >= MAX_DEPTH {
        return;
    }
    for field in &ty.fields {
        if field.arity != Arity::Single {
            continue;
        }
        let path = if prefix.is_empty() {
            field.name.clone()
        } else {
            format!("{prefix}.{}", field.name)
        };
        match &field.ty {
            FieldType::Bool => out.push(candidate(path, Kind::Bool)),
            FieldType::String { .. } => out.push(candidate(path, Kind::Text)),
            FieldType::Message(inner) => collect(root, inner, summary, path, depth + 1, out),
            other if is_number(other) => out.push(candidate(path, Kind::Number)),
            _ => {}
        }
    }
}

fn is_number(ty: &FieldType) -> bool {
    matches!(
        ty,
        FieldType::Int8
            | FieldType::Int16
            | FieldType::Int32
            | FieldType::Int64
            | FieldType::UInt8
            | FieldType::UInt16
            | FieldType::UInt32
            | FieldType::UInt64
            | FieldType::Float32
            | FieldType::Float64
    )
}

fn field_text(candidate: &Candidate) -> String {
    if candidate.path.is_empty() {
        candidate.topic.clone()
    } else {
        format!("{}.{}", candidate.topic, candidate.path)
    }
}

fn kind_noun(kind: Kind) -> &'static str {
    match kind {
        Kind::Number => "a number",
        Kind::Bool => "a bool",
        Kind::Text => "a string",
        Kind::Vec2 => "x and y as a vec2",
        Kind::Quaternion => "a quaternion",
    }
}

fn rate(rate: Option<f64>) -> String {
    rate.map(|r| format!(", {r:.1} Hz")).unwrap_or_default()
}

fn comment(text: &str) -> String {
    format!("  # {text}")
}

fn toml_string(text: &str) -> String {
    toml_edit::Value::from(text).to_string().trim().to_owned()
}

fn toml_key(name: &str) -> String {
    if name
        .chars()
        .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
    {
        name.to_owned()
    } else {
        toml_string(name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn words_of_names() {
        assert_eq!(words("ballLoc"), ["ball", "loc"]);
        assert_eq!(
            words("/vision/ball.pose.position"),
            ["vision", "ball", "pose", "position"]
        );
        assert_eq!(words("time_in_kick"), ["time", "in", "kick"]);
        assert_eq!(words("robotAng2"), ["robot", "ang2"]);
    }
}
