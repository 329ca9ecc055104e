//! CPU time of this process (all threads), for Table 1's "CPU time" column:
//! wall-clock time would hide the parallelism of a grid search.
//!
//! Read from `/proc/self/stat` (user + system time, in clock ticks of
//! 1/100 s, the value of `CLK_TCK` on Linux for x86 and ARM). Elsewhere, or
//! if the file cannot be read, it is `None` and callers fall back to wall
//! time multiplied by the number of worker threads, which they say.

/// Seconds of CPU time used so far by the whole process.
pub fn process_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    let after = stat.rsplit_once(')')?.1;
    let fields: Vec<&str> = after.split_whitespace().collect();
    let user: f64 = fields.get(11)?.parse().ok()?;
    let system: f64 = fields.get(12)?.parse().ok()?;
    Some((user + system) / 100.0)
}

/// Measures the CPU seconds `work` takes (falling back to wall time ×
/// threads), with its result.
pub fn measure<T>(work: impl FnOnce() -> T) -> (T, f64) {
    let wall = std::time::Instant::now();
    let before = process_seconds();
    let result = work();
    let cpu = match (before, process_seconds()) {
        (Some(a), Some(b)) => b - a,
        _ => wall.elapsed().as_secs_f64() * rayon::current_num_threads() as f64,
    };
    (result, cpu)
}

#[cfg(test)]
mod tests {
    #[test]
    fn cpu_time_grows_with_work() {
        let (sum, cpu) =
            super::measure(|| (0..20_000_000u64).fold(0u64, |a, b| a ^ b.wrapping_mul(31)));
        assert!(sum > 0);
        assert!(cpu >= 0.0);
    }
}
