//! One random-access interface over both trace formats: [`TraceFile`]
//! opens a JSON Lines or MCAP trace by its extension and finds elements by
//! `t` without reading the whole file into memory.

use std::path::Path;

use super::ros2::RosMapping;
use super::{JsonlTrace, McapTrace, RosError, RosTrace, TraceElement, TraceError, TraceFormat};

/// A trace opened for random access by `t`: a file in either of srtr's
/// formats, or a mapped ROS 2 recording.
#[derive(Debug)]
pub enum TraceFile {
    Jsonl(JsonlTrace),
    Mcap(McapTrace),
    Ros(Box<RosTrace>),
}

impl TraceFile {
    /// Opens the trace at `path` by its extension: `.jsonl` or `.ndjson`
    /// (JSON Lines, `topic` unused) or `.mcap` (channel `topic`, default
    /// [`super::DEFAULT_TOPIC`]), in any case.
    pub fn open(path: &Path, topic: Option<&str>) -> Result<TraceFile, TraceError> {
        let recording = || TraceError {
            path: path.to_owned(),
            line: None,
            message: "a ROS 2 recording: say how its topics make trace elements in srtr.toml, \
                      a `[traces.NAME]` table with `path`, `tick`, `state`, `inputs` and `vars` \
                      (`srtr trace map PATH --bag BAG` prints one)"
                .to_owned(),
        };
        match TraceFormat::from_path(path) {
            Some(TraceFormat::Jsonl) => JsonlTrace::open(path).map(TraceFile::Jsonl),
            Some(TraceFormat::Mcap) => {
                McapTrace::open(path, topic)
                    .map(TraceFile::Mcap)
                    .map_err(|error| {
                        if topic.is_none() && super::Recording::is_recording(path) {
                            recording()
                        } else {
                            error
                        }
                    })
            }
            None if super::Recording::is_recording(path) => Err(recording()),
            None => Err(TraceError {
                path: path.to_owned(),
                line: None,
                message: "cannot tell the trace format: expected a file ending in `.jsonl`, \
                          `.ndjson` or `.mcap`"
                    .to_owned(),
            }),
        }
    }

    /// Opens the ROS 2 recording at `path` (a rosbag2 folder, `.mcap` or
    /// `.db3`) as `mapping` says; `.msg` files are looked for under the
    /// mapping's `msg_path` and then `ament_prefix_path`.
    pub fn open_ros(
        path: &Path,
        mapping: &RosMapping,
        ament_prefix_path: &[std::path::PathBuf],
    ) -> Result<TraceFile, RosError> {
        RosTrace::open(path, mapping, ament_prefix_path).map(|t| TraceFile::Ros(Box::new(t)))
    }

    /// The element recorded at timestep `t`, if there is one.
    pub fn get(&mut self, t: u64) -> Result<Option<TraceElement>, TraceError> {
        match self {
            TraceFile::Jsonl(trace) => trace.get(t),
            TraceFile::Mcap(trace) => trace.get(t),
            TraceFile::Ros(trace) => trace.get(t),
        }
    }

    /// Seconds since the recording's first message of timestep `t`, for a
    /// ROS 2 recording; else the element's `stamp` is all there is.
    pub fn time_of(&self, t: u64) -> Option<f64> {
        match self {
            TraceFile::Ros(trace) => trace.time_of(t),
            _ => None,
        }
    }

    /// The timestep that `time = seconds` names (SPEC §5.1): the last tick
    /// at or before it. Only a ROS 2 recording has ticks; for another
    /// trace, and for a time before the first tick, the error says why.
    pub fn t_at_time(&self, seconds: f64) -> Result<u64, String> {
        match self {
            TraceFile::Ros(trace) => trace.t_at_time(seconds),
            TraceFile::Jsonl(_) | TraceFile::Mcap(_) => Err(format!(
                "a time names a tick of a ROS 2 recording, and {} is a trace file of srtr's own, \
                 whose elements have no time; name the timestep instead (`t = 5`, `--at 5`)",
                self.path().display()
            )),
        }
    }

    /// For a ROS 2 recording, the RSM type of what is mapped to input (or,
    /// with `var`, var) `name`; `None` when not mapped or not a recording.
    pub fn mapped_type(&self, name: &str, var: bool) -> Option<&'static str> {
        match self {
            TraceFile::Ros(trace) => trace.value_type(name, var),
            _ => None,
        }
    }

    /// A second reader of the same trace, for walking stretches of it side
    /// by side: a JSON Lines trace shares its index (the file is not read
    /// again), an MCAP file reads its summary again. `None` for a ROS 2
    /// recording, which one reader walks.
    pub fn another_reader(&self) -> Option<Result<TraceFile, TraceError>> {
        match self {
            TraceFile::Jsonl(trace) => Some(trace.another_reader().map(TraceFile::Jsonl)),
            TraceFile::Mcap(trace) => {
                Some(McapTrace::open(trace.path(), Some(trace.topic())).map(TraceFile::Mcap))
            }
            TraceFile::Ros(_) => None,
        }
    }

    /// Whether [`TraceFile::json_at`] has elements as JSON (srtr's own
    /// formats); else walk with [`TraceFile::element_at`].
    pub fn has_json(&self) -> bool {
        !matches!(self, TraceFile::Ros(_))
    }

    /// The number of elements.
    pub fn len(&self) -> usize {
        match self {
            TraceFile::Jsonl(trace) => trace.len(),
            TraceFile::Mcap(trace) => trace.len(),
            TraceFile::Ros(trace) => trace.len(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The first and the last `t`, or `None` for an empty trace.
    pub fn t_range(&self) -> Option<(u64, u64)> {
        match self {
            TraceFile::Jsonl(trace) => trace.t_range(),
            TraceFile::Mcap(trace) => trace.t_range(),
            TraceFile::Ros(trace) => trace.t_range(),
        }
    }

    /// Every timestep, in order (for an MCAP trace, each chunk is read once).
    pub fn timesteps(&mut self) -> Result<Vec<u64>, TraceError> {
        match self {
            TraceFile::Jsonl(trace) => Ok(trace.timesteps()),
            TraceFile::Mcap(trace) => trace.timesteps(),
            TraceFile::Ros(trace) => Ok(trace.timesteps()),
        }
    }

    pub fn path(&self) -> &Path {
        match self {
            TraceFile::Jsonl(trace) => trace.path(),
            TraceFile::Mcap(trace) => trace.path(),
            TraceFile::Ros(trace) => trace.path(),
        }
    }

    /// The timesteps present just below and just above `t` (both
    /// strictly), as [`super::Trace::nearest`] gives them. For MCAP this may
    /// decompress the chunk around `t`.
    pub fn nearest(&mut self, t: u64) -> Result<(Option<u64>, Option<u64>), TraceError> {
        match self {
            TraceFile::Jsonl(trace) => Ok(trace.nearest(t)),
            TraceFile::Mcap(trace) => trace.nearest(t),
            TraceFile::Ros(trace) => Ok(trace.nearest(t)),
        }
    }

    /// Element `position` (0-based, in order of `t`, below
    /// [`TraceFile::len`]): walking the positions in order reads the file
    /// once, one MCAP chunk at a time.
    pub fn element_at(&mut self, position: usize) -> Result<Option<TraceElement>, TraceError> {
        match self {
            TraceFile::Jsonl(trace) => trace.element_at(position),
            TraceFile::Mcap(trace) => trace.element_at(position),
            TraceFile::Ros(trace) => trace.element_at(position),
        }
    }

    /// Element `position` as its JSON, stored, with the `t` the index
    /// gives it: for [`crate::eval::Decoder`], which reads it straight into
    /// an environment. [`TraceFile::element_at`] reads the same element
    /// with every check, and says what is wrong with it.
    pub fn json_at(&mut self, position: usize) -> Result<Option<(u64, &[u8])>, TraceError> {
        match self {
            TraceFile::Jsonl(trace) => trace.json_at(position),
            TraceFile::Mcap(trace) => trace.json_at(position),
            TraceFile::Ros(_) => Ok(None),
        }
    }

    /// The range of `t` for messages: `t = 0..=8`, or `no elements`.
    pub fn range_text(&self) -> String {
        match self.t_range() {
            Some((first, last)) => format!("t = {first}..={last}"),
            None => "no elements".to_owned(),
        }
    }
}

#[cfg(test)]
mod tests {
    use std::collections::BTreeMap;
    use std::path::PathBuf;

    use super::*;
    use crate::trace::{Trace, TraceValue, TraceWriter, read_jsonl, read_mcap};

    /// Checks that `file` holds exactly the elements of `trace`, by `t`,
    /// including the timesteps in between and around that hold none.
    fn assert_same(file: &mut TraceFile, trace: &Trace) {
        assert_eq!(file.len(), trace.len());
        assert_eq!(file.is_empty(), trace.is_empty());
        assert_eq!(file.t_range(), trace.t_range());
        assert_eq!(file.path(), trace.path());
        let timesteps: Vec<u64> = trace.iter().map(|e| e.t).collect();
        assert_eq!(file.timesteps().expect("lists"), timesteps);
        let last = trace.t_range().map_or(0, |(_, last)| last);
        for t in 0..=last + 2 {
            let found = file.get(t).expect("reads");
            assert_eq!(found.as_ref(), trace.get(t), "t {t}");
        }
        assert_eq!(file.get(u64::MAX).expect("reads"), None);
        for t in 0..=last + 2 {
            assert_eq!(file.nearest(t).expect("reads"), trace.nearest(t), "t {t}");
        }
        for (position, element) in trace.iter().enumerate() {
            assert_eq!(
                file.element_at(position).expect("reads").as_ref(),
                Some(element)
            );
        }
        assert_eq!(file.element_at(trace.len()).expect("reads"), None);
        assert_eq!(file.range_text(), trace.range_text());
    }

    fn element(t: u64) -> TraceElement {
        let x = t as f64 * 0.1;
        TraceElement {
            t,
            state: if t.is_multiple_of(7) { "KICK" } else { "GOTO" }.to_owned(),
            inputs: BTreeMap::from([
                ("ballLoc".to_owned(), TraceValue::Vec2([x.sin(), x.cos()])),
                ("time".to_owned(), TraceValue::Num(x / 3.0)),
                ("ok".to_owned(), TraceValue::Bool(t.is_multiple_of(2))),
            ]),
            vars: BTreeMap::from([("lastKick".to_owned(), TraceValue::Num(1.0 / (t + 1) as f64))]),
            stamp: (!t.is_multiple_of(3)).then_some(1_700_000_000.0 + x),
        }
    }

    /// Writes elements at timesteps with gaps, enough for several MCAP chunks.
    fn write(path: &Path, format: TraceFormat) {
        let mut writer = TraceWriter::create(path, format, None, None).expect("creates");
        for t in (0..6000).filter(|t| t % 5 != 3) {
            writer.write(&element(t)).expect("writes");
        }
        writer.finish().expect("finishes");
    }

    #[test]
    fn the_fig3_sample_reads_as_read_jsonl_reads_it() {
        let path =
            PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../samples/fig3/traces/run1.jsonl");
        let trace = read_jsonl(&path).expect("the sample reads");
        let mut file = TraceFile::open(&path, None).expect("the sample opens");
        assert!(matches!(file, TraceFile::Jsonl(_)));
        assert!(!file.is_empty());
        assert_same(&mut file, &trace);
    }

    #[test]
    fn written_traces_read_back_in_both_formats() {
        let dir = tempfile::tempdir().expect("a temporary directory");
        for name in ["run.jsonl", "run.NDJSON", "run.mcap"] {
            let path = dir.path().join(name);
            let format = TraceFormat::from_path(&path).expect("a trace extension");
            write(&path, format);
            let trace = match format {
                TraceFormat::Jsonl => read_jsonl(&path),
                TraceFormat::Mcap => read_mcap(&path, None),
            }
            .expect("reads whole");
            assert_eq!(trace.len(), 4800, "{name}");
            let mut file = TraceFile::open(&path, None).expect("opens");
            assert_eq!(
                matches!(file, TraceFile::Mcap(_)),
                format == TraceFormat::Mcap
            );
            assert_same(&mut file, &trace);
            // Backwards and jumping about, as an evaluator may.
            for t in [5999, 0, 3001, 2, 5998, 1] {
                assert_eq!(file.get(t).expect("reads").as_ref(), trace.get(t));
            }
        }
    }

    #[test]
    fn empty_traces_open() {
        let dir = tempfile::tempdir().expect("a temporary directory");
        for name in ["empty.jsonl", "empty.mcap"] {
            let path = dir.path().join(name);
            let format = TraceFormat::from_path(&path).expect("a trace extension");
            TraceWriter::create(&path, format, None, None)
                .expect("creates")
                .finish()
                .expect("finishes");
            let mut file = TraceFile::open(&path, None).expect("opens");
            assert!(file.is_empty(), "{name}");
            assert_eq!(file.t_range(), None);
            assert_eq!(file.get(0).expect("reads"), None);
        }
    }

    #[test]
    fn the_extension_decides_and_errors_pass_through() {
        let dir = tempfile::tempdir().expect("a temporary directory");
        let path = dir.path().join("run.txt");
        std::fs::write(&path, "{\"t\": 0, \"state\": \"A\"}\n").expect("write");
        let error = TraceFile::open(&path, None).expect_err("not a trace extension");
        assert_eq!(error.path, path);
        assert_eq!(
            error.message,
            "cannot tell the trace format: expected a file ending in `.jsonl`, `.ndjson` or `.mcap`"
        );

        let path = dir.path().join("bad.jsonl");
        std::fs::write(
            &path,
            "{\"t\": 0, \"state\": \"A\"}\n{\"t\": 1 \"state\": \"A\"}\n",
        )
        .expect("write");
        let error = TraceFile::open(&path, None).expect_err("malformed line 2");
        assert_eq!(error.line, Some(2));
        assert_eq!(
            error.message,
            "malformed JSON at column 9: expected `,` or `}`"
        );

        // A JSON Lines file named `.mcap` is not an MCAP file.
        let path = dir.path().join("lies.mcap");
        std::fs::write(&path, "{\"t\": 0, \"state\": \"A\"}\n").expect("write");
        let error = TraceFile::open(&path, None).expect_err("not MCAP");
        assert_eq!(
            error.message,
            "not an MCAP file: it does not start with the MCAP magic bytes"
        );

        let path = dir.path().join("missing.mcap");
        let error = TraceFile::open(&path, None).expect_err("no such file");
        assert!(error.message.starts_with("cannot read the trace: "));
    }

    #[test]
    fn an_mcap_topic_is_passed_on() {
        let dir = tempfile::tempdir().expect("a temporary directory");
        let path = dir.path().join("robot.mcap");
        let mut writer = TraceWriter::create(&path, TraceFormat::Mcap, Some("/robot/trace"), None)
            .expect("creates");
        writer.write(&element(4)).expect("writes");
        writer.finish().expect("finishes");
        let mut file = TraceFile::open(&path, Some("/robot/trace")).expect("opens");
        assert_eq!(file.get(4).expect("reads"), Some(element(4)));
        assert!(TraceFile::open(&path, None).is_err());
    }
}
