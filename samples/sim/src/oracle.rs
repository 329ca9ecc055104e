//! The correction oracle: it plays the roboticist who watches a failed run
//! and says "had it kicked here, it would have scored".
//!
//! The rule, for one failed episode run with parameters P:
//! 1. Replay the episode, keeping every trace element τ_t, the state the
//!    transition function chose at t, and the world before each tick.
//! 2. For t = 0, 1, 2, … (earliest first), take the states S that the
//!    residual of the transition function at τ_t can return (SPEC §3: the
//!    states some values of the repairable parameters would choose there)
//!    other than the one it did choose; try them in the machine's order of
//!    states.
//! 3. For each, replay from the world at t with the transition at t forced
//!    to S and everything after it left to the machine with P. Such a
//!    (t, S) *saves* the episode when the replay succeeds and a repair of
//!    that correction alone can satisfy it within the parameters' bounds.
//! 4. The first saving (t₀, S) opens a stretch: the ticks t₀, t₀+1, … from
//!    which forcing S also saves the episode (up to [`MAX_STRETCH`] ticks,
//!    and only while the machine itself did not choose S). The correction
//!    is the middle of that stretch: at τ_t, expect S.
//!
//! Step 4 is what a roboticist does when pointing at a log: "it should
//! have kicked *here*", at a moment when kicking clearly works, not at the
//! first tick at which a kick would only just have worked. Corrections on
//! the very edge of what works make the repair loosen thresholds exactly
//! to that edge, and the repaired machine then fails half the time near it.
//!
//! Restricting S to what the residual can return keeps the oracle to
//! corrections a parameter repair can act on; a roboticist would also
//! point at moments no parameter explains, and the repair would report them
//! as impossible. An episode with no such (t, S) yields no correction.
//! Forcing one transition and continuing with P is what "had it done this
//! here" means: the oracle never changes the controllers or the world.

use srtr_core::machine::StateId;
use srtr_core::repair::{self, CorrectionInput, Options};
use srtr_core::residual;

use crate::runner::{Behavior, Gap, Record, Runner, SimError, Step};

/// The longest stretch of saving ticks the oracle looks at (half a second
/// at 60 Hz): the correction sits at most this far into it, halved.
pub const MAX_STRETCH: usize = 30;

/// A correction found in one episode.
#[derive(Clone, Debug)]
pub struct Found {
    /// The tick and the state the machine should have chosen there.
    pub t: u64,
    pub expected: StateId,
    /// What it chose.
    pub actual: StateId,
    /// The first tick from which forcing `expected` saves the episode, and
    /// how many consecutive ticks do (at most [`MAX_STRETCH`]).
    pub first_t: u64,
    pub stretch: usize,
    /// The whole failed episode, for the trace file.
    pub steps: Vec<Step>,
    /// Replays tried before this one succeeded.
    pub replays: usize,
}

/// The earliest correction that turns this failed episode into a success;
/// `None` when the episode succeeds anyway or no single forced transition
/// saves it.
pub fn find<B: Behavior>(
    runner: &Runner<B>,
    params: &[f64],
    scenario: &B::Scenario,
    gap: Gap,
    options: &Options,
) -> Result<Option<Found>, SimError> {
    let record = Record {
        steps: true,
        worlds: true,
    };
    let episode = runner.run(params, scenario, gap, record)?;
    if episode.success() {
        return Ok(None);
    }
    let machine = &runner.machine;
    let symbolic = |id| runner.repairability.is_repairable(id);
    let mut replays = 0;
    let saves = |i: usize, state: StateId, replays: &mut usize| -> Result<bool, SimError> {
        let step = &episode.steps[i];
        *replays += 1;
        let replay = runner.run_from(
            params,
            episode.worlds[i].clone(),
            episode.states[i],
            step.t,
            Some((step.t, state)),
            Record::default(),
        )?;
        Ok(replay.success() && repairable(runner, params, step, state, options)?)
    };
    for (i, step) in episode.steps.iter().enumerate() {
        let Ok(residual) = residual::residual(machine, params, &symbolic, &step.env) else {
            continue;
        };
        for candidate in residual.returnable_states() {
            if candidate == step.next || !saves(i, candidate, &mut replays)? {
                continue;
            }
            // The stretch of ticks from which the same forced transition
            // saves the episode; the correction points at its middle.
            let mut end = i + 1;
            while end < episode.steps.len()
                && end - i < MAX_STRETCH
                && episode.steps[end].next != candidate
                && saves(end, candidate, &mut replays)?
            {
                end += 1;
            }
            let middle = i + (end - i - 1) / 2;
            let chosen = &episode.steps[middle];
            return Ok(Some(Found {
                t: chosen.t,
                expected: candidate,
                actual: chosen.next,
                first_t: step.t,
                stretch: end - i,
                steps: episode.steps,
                replays,
            }));
        }
    }
    Ok(None)
}

/// Whether a repair of this one correction satisfies it.
fn repairable<B: Behavior>(
    runner: &Runner<B>,
    params: &[f64],
    step: &Step,
    expected: StateId,
    options: &Options,
) -> Result<bool, SimError> {
    let machine = crate::repair::with_values(&runner.machine, params);
    // Within the bounds at any cost: how much a correction is worth is the
    // repair's trade-off (H), not the oracle's.
    let options = Options {
        penalty: 1e6,
        ..*options
    };
    let correction = CorrectionInput {
        trace: "oracle".to_owned(),
        t: step.t,
        env: step.env.clone(),
        expected: expected.into(),
    };
    let outcome = repair::repair(&machine, &runner.repairability, &[correction], &options)
        .map_err(|e| SimError(format!("{} oracle: {e}", runner.behavior.name())))?;
    Ok(outcome.corrections.iter().all(|c| c.satisfied))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::deflector::Deflector;
    use crate::experiments::{self, MachineKind};

    #[test]
    fn a_correction_saves_its_episode() {
        let runner = Runner::new(Deflector).expect("the deflector binds");
        let options = MachineKind::Deflector
            .options()
            .expect("its srtr.toml parses");
        let params = runner.baseline();
        let mut saw_correction = false;
        for i in 0..20 {
            let scenario = experiments::train_scenario(&runner.behavior, 1, i);
            let found = find(&runner, &params, &scenario, Gap::Test, &options).expect("runs");
            let episode = runner
                .run(&params, &scenario, Gap::Test, Record::default())
                .expect("runs");
            match found {
                None => {}
                Some(found) => {
                    assert!(!episode.success());
                    assert_ne!(found.expected, found.actual);
                    assert!(found.t >= found.first_t);
                    assert!(found.t < found.first_t + found.stretch as u64);
                    // Forcing the correction alone turns the failure into a
                    // success.
                    let whole = runner
                        .run(
                            &params,
                            &scenario,
                            Gap::Test,
                            Record {
                                steps: false,
                                worlds: true,
                            },
                        )
                        .expect("runs");
                    let i = found.t as usize;
                    let replay = runner
                        .run_from(
                            &params,
                            whole.worlds[i].clone(),
                            whole.states[i],
                            found.t,
                            Some((found.t, found.expected)),
                            Record::default(),
                        )
                        .expect("replays");
                    assert!(replay.success());
                    saw_correction = true;
                }
            }
        }
        assert!(saw_correction);
        // In the tuning world the baseline works, so there is nothing to correct.
        let scenario = experiments::train_scenario(&runner.behavior, 1, 0);
        let tuned = runner
            .run(&params, &scenario, Gap::Tuning, Record::default())
            .expect("runs");
        if tuned.success() {
            let found = find(&runner, &params, &scenario, Gap::Tuning, &options).expect("runs");
            assert!(found.is_none());
        }
    }
}
