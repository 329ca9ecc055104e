//! Benchmarks of random access to an MCAP trace (issue targets, on a
//! 1,000,000-element trace of the fig3 attacker in zstd chunks:
//! `McapTrace::open` ≤ 50 ms median; `get` of a random `t` ≤ 2 ms median,
//! which decompresses one chunk; `get` of another element of the chunk last
//! read ≤ 50 µs median; peak resident memory ≤ 100 MB) and to the same trace
//! in JSON Lines (`JsonlTrace::open`, which reads the whole file to index its
//! lines, ≤ 2 s median; `get` of a random `t`, one line, ≤ 1 ms median).
//!
//! `cargo bench -p srtr-core --bench traces` writes each trace to a temporary
//! file, then prints the median, minimum and maximum of each, and the peak
//! resident memory of the whole run (`VmHWM`, writing included). The file was
//! just written, so reads come from the page cache: these are CPU costs, not
//! disk latencies.

use std::hint::black_box;
use std::path::Path;
use std::time::{Duration, Instant};

use srtr_core::trace::{JsonlTrace, McapTrace, TraceFormat, TraceWriter};

mod fixtures;

use fixtures::{Random, element, report};

const FIG3: &str = include_str!("../../samples/fig3/attacker.rsm");
const ELEMENTS: u64 = 1_000_000;

/// The peak resident memory of this process, in kB.
fn peak_resident_kb() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|line| line.starts_with("VmHWM:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

fn write_trace(path: &Path, format: TraceFormat) {
    let analysis = srtr_core::analyze(FIG3);
    let machine = analysis.runnable().expect("fig3 checks clean");
    let schema = srtr_core::trace::element_schema(machine);
    let start = Instant::now();
    let mut writer = TraceWriter::create(path, format, None, Some(schema)).expect("creates");
    for t in 0..ELEMENTS {
        writer.write(&element(t)).expect("writes");
    }
    writer.finish().expect("finishes");
    let size = std::fs::metadata(path).expect("written").len();
    println!(
        "wrote {ELEMENTS} elements in {:.2?}: {:.1} MB ({:.0} bytes an element)",
        start.elapsed(),
        size as f64 / 1e6,
        size as f64 / ELEMENTS as f64
    );
}

fn main() {
    let dir = tempfile::tempdir().expect("a temporary directory");
    let path = dir.path().join("fig3.mcap");
    write_trace(&path, TraceFormat::Mcap);

    let samples: Vec<Duration> = (0..60)
        .map(|_| {
            let start = Instant::now();
            black_box(McapTrace::open(&path, None).expect("opens"));
            start.elapsed()
        })
        .collect();
    report("McapTrace::open", samples, Duration::from_millis(50));

    let mut trace = McapTrace::open(&path, None).expect("opens");
    assert_eq!(trace.len() as u64, ELEMENTS);
    assert!(!trace.indexed_by_scan());
    let expected = element(123_456);
    assert_eq!(trace.get(123_456).expect("reads"), Some(expected));

    let mut random = Random(0x9E37_79B9_7F4A_7C15);
    let mut random_samples = Vec::new();
    let mut same_chunk_samples = Vec::new();
    for _ in 0..400 {
        let t = random.below(ELEMENTS - 1);
        let start = Instant::now();
        let found = trace.get(black_box(t)).expect("reads");
        random_samples.push(start.elapsed());
        assert!(found.is_some());
        // The neighbour is in the same chunk, but for the rare chunk end.
        let start = Instant::now();
        let found = trace.get(black_box(t + 1)).expect("reads");
        same_chunk_samples.push(start.elapsed());
        assert!(found.is_some());
    }
    report(
        "McapTrace::get, random t (one chunk)",
        random_samples,
        Duration::from_millis(2),
    );
    report(
        "McapTrace::get, t in the chunk last read",
        same_chunk_samples,
        Duration::from_micros(50),
    );
    drop(trace);

    bench_jsonl(dir.path());

    match peak_resident_kb() {
        Some(kb) => {
            let mb = kb as f64 / 1024.0;
            let verdict = if mb <= 100.0 { "ok" } else { "OVER TARGET" };
            println!(
                "peak resident memory (VmHWM)                 {mb:.1} MB (target 100 MB: {verdict})"
            );
        }
        None => println!("peak resident memory: /proc/self/status has no VmHWM"),
    }
}

/// The JSON Lines part: indexing the whole file, then single lines.
fn bench_jsonl(dir: &Path) {
    let path = dir.join("fig3.jsonl");
    write_trace(&path, TraceFormat::Jsonl);

    let samples: Vec<Duration> = (0..5)
        .map(|_| {
            let start = Instant::now();
            black_box(JsonlTrace::open(&path).expect("opens"));
            start.elapsed()
        })
        .collect();
    report("JsonlTrace::open (index)", samples, Duration::from_secs(2));

    let mut trace = JsonlTrace::open(&path).expect("opens");
    assert_eq!(trace.len() as u64, ELEMENTS);
    assert_eq!(trace.t_range(), Some((0, ELEMENTS - 1)));
    let expected = element(123_456);
    assert_eq!(trace.get(123_456).expect("reads"), Some(expected));

    let mut random = Random(0xD1B5_4A32_D192_ED03);
    let samples: Vec<Duration> = (0..400)
        .map(|_| {
            let t = random.below(ELEMENTS);
            let start = Instant::now();
            let found = trace.get(black_box(t)).expect("reads");
            let elapsed = start.elapsed();
            assert!(found.is_some());
            elapsed
        })
        .collect();
    report(
        "JsonlTrace::get, random t (one line)",
        samples,
        Duration::from_millis(1),
    );
}
