//! Running a machine in a simulator: each tick the `.rsm` transition function
//! (evaluated by srtr-core) picks the state, then the state's controller —
//! Rust code, the paper's emission function — acts and the world advances.
//!
//! A [`Behavior`] is one of the paper's robots: its machine's source, its
//! scenarios, its world and its controllers. A [`Runner`] binds a behavior to
//! its checked machine once (which observation feeds which input or var,
//! which controller serves which state) and then runs episodes with any
//! parameter values, optionally recording every trace element, forcing one
//! transition (for the correction oracle), or keeping a snapshot of the world
//! at every tick (so the oracle can replay from there). The runner does no
//! I/O; [`Runner::element`] turns a recorded step into a SPEC §5 element for
//! whoever writes traces.

use std::collections::BTreeMap;
use std::fmt;

use nalgebra::Vector2;
use srtr_core::eval::{self, Env, Value};
use srtr_core::machine::{Machine, StateId};
use srtr_core::repairability::{self, Repairabilities};
use srtr_core::trace::{TraceElement, TraceValue};
use srtr_core::types::Type;

use crate::rng::Rng;

/// The world an episode runs in: the one the baseline parameters were tuned
/// in, or the one they are tested (and repaired) in. The difference is the
/// paper's reality gap; each behavior documents its own.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Gap {
    Tuning,
    Test,
}

/// How an episode ended, or that it has not.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Outcome {
    Running,
    Success,
    Failure,
}

/// One of the paper's robots, as a simulator: everything but the transition
/// function, which is the machine's.
pub trait Behavior: Sync + Send {
    type Scenario: Clone + Send + Sync + fmt::Debug;
    type World: Clone + Send;
    /// The controller of one state.
    type Mode: Copy + Send + Sync + fmt::Debug;

    /// The machine's name, as the samples folder spells it.
    fn name(&self) -> &'static str;
    /// The `.rsm` source.
    fn source(&self) -> &'static str;
    /// The controller for the state named `state`.
    fn mode(&self, state: &str) -> Option<Self::Mode>;
    /// The names of the values [`Behavior::observe`] writes, in its order.
    /// Every input and var of the machine must be among them.
    fn observation_names(&self) -> &'static [&'static str];
    /// A scenario from this behavior's distribution.
    fn scenario(&self, rng: &mut Rng) -> Self::Scenario;
    fn world(&self, scenario: &Self::Scenario, gap: Gap) -> Self::World;
    /// What the robot perceives now (sensor latency included), and its
    /// program variables.
    fn observe(&self, world: &Self::World, out: &mut [Value]);
    /// One tick of `mode`'s controller and of the physics. `entered` is true
    /// on the first tick after the state changed.
    fn act(&self, world: &mut Self::World, mode: Self::Mode, entered: bool);
    fn outcome(&self, world: &Self::World) -> Outcome;
    /// The episode fails when it has not ended by then.
    fn max_ticks(&self) -> u64;
    /// Seconds per tick.
    fn dt(&self) -> f64;
}

/// Why a behavior cannot run with its machine, or an episode stopped.
#[derive(Clone, Debug, PartialEq)]
pub struct SimError(pub String);

impl fmt::Display for SimError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for SimError {}

/// One recorded tick: the trace element τ_t (as a bound environment) and the
/// state the transition function chose.
#[derive(Clone, Debug, PartialEq)]
pub struct Step {
    pub t: u64,
    pub env: Env,
    pub next: StateId,
}

/// What [`Runner::run`] records besides the outcome.
#[derive(Clone, Copy, Debug, Default)]
pub struct Record {
    /// Every step ([`Episode::steps`]).
    pub steps: bool,
    /// The world before each tick ([`Episode::worlds`]).
    pub worlds: bool,
}

/// One finished episode.
#[derive(Clone, Debug)]
pub struct Episode<W> {
    pub outcome: Outcome,
    /// Ticks run.
    pub ticks: u64,
    pub steps: Vec<Step>,
    /// `worlds[i]` is the world at the start of tick `steps[i].t`, with the
    /// state before it in `states[i]`.
    pub worlds: Vec<W>,
    pub states: Vec<StateId>,
}

impl<W> Episode<W> {
    pub fn success(&self) -> bool {
        self.outcome == Outcome::Success
    }
}

/// A behavior bound to its checked machine.
#[derive(Debug)]
pub struct Runner<B: Behavior> {
    pub behavior: B,
    pub machine: Machine,
    pub repairability: Repairabilities,
    /// The controller of each state, by [`StateId`].
    modes: Vec<B::Mode>,
    /// For each input and var, its index in the observation.
    input_slots: Vec<usize>,
    var_slots: Vec<usize>,
}

impl<B: Behavior> Runner<B> {
    /// Checks the machine and binds it to the behavior: every state needs a
    /// controller and every input and var an observation of its type.
    pub fn new(behavior: B) -> Result<Runner<B>, SimError> {
        let name = behavior.name();
        let analysis = srtr_core::analyze(behavior.source());
        let Some(machine) = analysis.runnable().cloned() else {
            let messages: Vec<String> = analysis
                .diagnostics
                .iter()
                .filter(|d| d.is_error())
                .map(|d| d.message.clone())
                .collect();
            return Err(SimError(format!(
                "the {name} machine has errors: {}",
                messages.join("; ")
            )));
        };
        let modes = machine
            .states
            .iter()
            .map(|s| {
                behavior.mode(&s.name).ok_or_else(|| {
                    SimError(format!(
                        "the {name} simulator has no controller for state `{}`",
                        s.name
                    ))
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        let names = behavior.observation_names();
        // One observation of a sample world, to check the types.
        let world = behavior.world(&behavior.scenario(&mut Rng::new(0)), Gap::Tuning);
        let mut sample = vec![Value::Num(0.0); names.len()];
        behavior.observe(&world, &mut sample);
        let slots = |slots: &[srtr_core::machine::Slot], kind: &str| {
            slots
                .iter()
                .map(|slot| {
                    let index = names.iter().position(|n| *n == slot.name).ok_or_else(|| {
                        SimError(format!(
                            "the {name} simulator does not observe {kind} `{}`",
                            slot.name
                        ))
                    })?;
                    let fits = matches!(
                        (sample[index], slot.ty),
                        (Value::Num(_), Type::Num)
                            | (Value::Bool(_), Type::Bool)
                            | (Value::Vec2(_), Type::Vec2)
                    );
                    if !fits {
                        return Err(SimError(format!(
                            "the {name} simulator's `{}` does not have the type {kind} `{}: {}` declares",
                            slot.name, slot.name, slot.ty
                        )));
                    }
                    Ok(index)
                })
                .collect::<Result<Vec<_>, _>>()
        };
        let input_slots = slots(&machine.inputs, "input")?;
        let var_slots = slots(&machine.vars, "var")?;
        let repairability = repairability::analyze(&machine);
        Ok(Runner {
            behavior,
            machine,
            repairability,
            modes,
            input_slots,
            var_slots,
        })
    }

    /// The machine's parameter values as written in its source.
    pub fn baseline(&self) -> Vec<f64> {
        self.machine.param_values()
    }

    /// Runs one episode from the scenario's start.
    pub fn run(
        &self,
        params: &[f64],
        scenario: &B::Scenario,
        gap: Gap,
        record: Record,
    ) -> Result<Episode<B::World>, SimError> {
        let world = self.behavior.world(scenario, gap);
        self.run_from(params, world, self.machine.start, 0, None, record)
    }

    /// Runs from `world` at tick `t0` in `state`; when `force` is
    /// `Some((t, s))`, the transition at tick `t` returns `s` whatever the
    /// transition function says.
    pub fn run_from(
        &self,
        params: &[f64],
        mut world: B::World,
        mut state: StateId,
        t0: u64,
        force: Option<(u64, StateId)>,
        record: Record,
    ) -> Result<Episode<B::World>, SimError> {
        let names = self.behavior.observation_names();
        let mut observation = vec![Value::Num(0.0); names.len()];
        let mut env = Env {
            state,
            inputs: vec![Value::Num(0.0); self.input_slots.len()],
            vars: vec![Value::Num(0.0); self.var_slots.len()],
        };
        let mut episode = Episode {
            outcome: Outcome::Running,
            ticks: 0,
            steps: Vec::new(),
            worlds: Vec::new(),
            states: Vec::new(),
        };
        let mut previous = None;
        for t in t0..self.behavior.max_ticks() {
            self.behavior.observe(&world, &mut observation);
            env.state = state;
            for (slot, &index) in env.inputs.iter_mut().zip(&self.input_slots) {
                *slot = observation[index];
            }
            for (slot, &index) in env.vars.iter_mut().zip(&self.var_slots) {
                *slot = observation[index];
            }
            let next = match force {
                Some((ft, forced)) if ft == t => forced,
                _ => eval::next_state(&self.machine, params, &env).map_err(|e| {
                    SimError(format!(
                        "{}: the transition function failed at t={t}: {e}",
                        self.behavior.name()
                    ))
                })?,
            };
            if record.worlds {
                episode.worlds.push(world.clone());
                episode.states.push(state);
            }
            if record.steps {
                episode.steps.push(Step {
                    t,
                    env: env.clone(),
                    next,
                });
            }
            let entered = previous != Some(next);
            previous = Some(next);
            state = next;
            self.behavior
                .act(&mut world, self.modes[next.index()], entered);
            episode.ticks = t + 1 - t0;
            let outcome = self.behavior.outcome(&world);
            if outcome != Outcome::Running {
                episode.outcome = outcome;
                return Ok(episode);
            }
        }
        episode.outcome = Outcome::Failure;
        Ok(episode)
    }

    /// The success rate of `params` on `scenarios` in `gap`'s world, on
    /// the calling thread ([`crate::experiments::success_rate`] runs them
    /// in parallel).
    pub fn success_rate(
        &self,
        params: &[f64],
        scenarios: &[B::Scenario],
        gap: Gap,
    ) -> Result<f64, SimError> {
        if scenarios.is_empty() {
            return Ok(0.0);
        }
        let mut successes = 0;
        for s in scenarios {
            successes += self.run(params, s, gap, Record::default())?.success() as usize;
        }
        Ok(successes as f64 / scenarios.len() as f64)
    }

    /// The step as a SPEC §5 trace element, stamped at `t · dt` seconds.
    pub fn element(&self, step: &Step) -> TraceElement {
        let convert = |value: &Value| match *value {
            Value::Num(x) => TraceValue::Num(x),
            Value::Bool(b) => TraceValue::Bool(b),
            Value::Vec2(v) => TraceValue::Vec2([v.x, v.y]),
            Value::State(s) => TraceValue::Other(serde_json::Value::String(
                self.machine.state(s).name.clone(),
            )),
        };
        let map = |slots: &[srtr_core::machine::Slot], values: &[Value]| {
            slots
                .iter()
                .zip(values)
                .map(|(slot, value)| (slot.name.clone(), convert(value)))
                .collect::<BTreeMap<_, _>>()
        };
        TraceElement {
            t: step.t,
            state: self.machine.state(step.env.state).name.clone(),
            inputs: map(&self.machine.inputs, &step.env.inputs),
            vars: map(&self.machine.vars, &step.env.vars),
            stamp: Some(step.t as f64 * self.behavior.dt()),
        }
    }

    pub fn state_name(&self, id: StateId) -> &str {
        &self.machine.state(id).name
    }
}

/// A `vec2` observation.
pub fn vec2(v: Vector2<f64>) -> Value {
    Value::Vec2(v)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::attacker::Attacker;
    use crate::docker::Docker;

    #[test]
    fn an_episode_is_deterministic_for_its_scenario() {
        let runner = Runner::new(Attacker).expect("the attacker binds");
        let scenario = runner.behavior.scenario(&mut Rng::derive(3, 9));
        let params = runner.baseline();
        let record = Record {
            steps: true,
            worlds: false,
        };
        let a = runner
            .run(&params, &scenario, Gap::Test, record)
            .expect("runs");
        let b = runner
            .run(&params, &scenario, Gap::Test, record)
            .expect("runs");
        assert_eq!(a.outcome, b.outcome);
        assert_eq!(a.steps, b.steps);
    }

    #[test]
    fn a_replay_from_a_snapshot_matches_the_original() {
        let runner = Runner::new(Docker).expect("the docker binds");
        let scenario = runner.behavior.scenario(&mut Rng::derive(3, 1));
        let params = runner.baseline();
        let record = Record {
            steps: true,
            worlds: true,
        };
        let whole = runner
            .run(&params, &scenario, Gap::Test, record)
            .expect("runs");
        let i = whole.steps.len() / 2;
        let replay = runner
            .run_from(
                &params,
                whole.worlds[i].clone(),
                whole.states[i],
                whole.steps[i].t,
                None,
                record,
            )
            .expect("replays");
        assert_eq!(replay.steps[..], whole.steps[i..]);
        assert_eq!(replay.outcome, whole.outcome);
    }

    #[test]
    fn trace_elements_have_the_machine_s_shape() {
        let runner = Runner::new(Attacker).expect("the attacker binds");
        let scenario = runner.behavior.scenario(&mut Rng::derive(3, 2));
        let record = Record {
            steps: true,
            worlds: false,
        };
        let episode = runner
            .run(&runner.baseline(), &scenario, Gap::Test, record)
            .expect("runs");
        let element = runner.element(&episode.steps[0]);
        assert_eq!(element.state, "Start");
        assert_eq!(element.inputs.len(), runner.machine.inputs.len());
        assert_eq!(element.vars.len(), runner.machine.vars.len());
        let env = srtr_core::eval::bind(&runner.machine, &element).expect("binds back");
        assert_eq!(env, episode.steps[0].env);
    }
}
