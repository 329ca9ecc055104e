//! The attacker (paper, Figure 1a): the emission functions of
//! samples/attacker/attacker.rsm, its scenarios and its reality gap.
//!
//! The robot starts at the centre spot facing the goal; the ball starts
//! anywhere on the field, lying still or rolling in any direction. Success
//! is a goal within ten seconds. Each state's controller:
//! - GoTo and Intercept: get just behind the ball as seen from the goal,
//!   facing the goal, aiming at where the ball will be (under the planning
//!   model's friction) and matching its velocity; GoTo, holding the ball on
//!   the dribbler, turns towards the goal;
//! - Catch: move onto the ball's path and face it, to take it on the
//!   dribbler;
//! - Kick: drive through the ball's contact point with the kicker armed,
//!   turning towards the goal;
//! - Start and End: stand still.
//!
//! The reality gap: the test world's ball rolls further (friction 0.3 instead
//! of 0.5 m/s²), the robot accelerates and turns more sluggishly,
//! perception lags by 3 ticks (50 ms), and the robot's gyro reads 0.2 rad/s
//! high, with noise (σ = 0.03 rad/s). The controllers still plan with the
//! tuning world's numbers, so they overshoot and settle less crisply, and
//! thresholds tuned in the tuning world wait for a precision that no longer
//! comes.

use nalgebra::Vector2;
use srtr_core::eval::Value;

use crate::rng::Rng;
use crate::runner::{Behavior, Gap, Outcome, vec2};
use crate::soccer::{
    self, BALL_RADIUS, Ball, Command, DT, PLANNING, Physics, ROBOT_RADIUS, Robot, Soccer,
};

pub const SOURCE: &str = include_str!("../../attacker/attacker.rsm");

/// The test world of the attacker and the deflector.
pub const TEST_PHYSICS: Physics = Physics {
    ball_friction: 0.3,
    robot_speed: 2.0,
    robot_accel: 2.4,
    robot_turn_rate: 6.0,
    robot_turn_accel: 20.0,
    latency: 3,
    gyro_bias: 0.2,
    gyro_noise: 0.03,
};

/// Where the ball starts and how it rolls; the robot always starts at the
/// origin facing +x.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Scenario {
    pub ball: Vector2<f64>,
    pub ball_vel: Vector2<f64>,
    /// Seeds the sensors' noise.
    pub noise_seed: u64,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    Idle,
    GoTo,
    Intercept,
    Catch,
    Kick,
}

#[derive(Clone, Debug)]
pub struct World {
    pub soccer: Soccer,
    pub time_in_kick: f64,
    /// The machine reached End without having kicked: the attempt is over.
    pub ended: bool,
}

#[derive(Clone, Copy, Debug, Default)]
pub struct Attacker;

const NAMES: &[&str] = &[
    "ballLoc",
    "ballVel",
    "robotLoc",
    "robotVel",
    "robotAng",
    "robotTurnRate",
    "goalLoc",
    "hasBall",
    "timeInKick",
    "kicked",
];

/// Distance between the robot's and the ball's centres when they touch.
const REACH: f64 = ROBOT_RADIUS + BALL_RADIUS;
/// How far behind the ball (centre to centre) GoTo and Intercept place the
/// robot, ready to kick.
const STANDOFF: f64 = REACH + 0.04;

impl Attacker {
    /// A scenario with the ball at `ball` rolling at `speed` towards
    /// `angle`, as Figure 8 sweeps them.
    pub fn scenario_at(ball: Vector2<f64>, speed: f64, angle: f64, noise_seed: u64) -> Scenario {
        Scenario {
            ball,
            ball_vel: Vector2::new(angle.cos(), angle.sin()) * speed,
            noise_seed,
        }
    }
}

impl Behavior for Attacker {
    type Scenario = Scenario;
    type World = World;
    type Mode = Mode;

    fn name(&self) -> &'static str {
        "attacker"
    }

    fn source(&self) -> &'static str {
        SOURCE
    }

    fn mode(&self, state: &str) -> Option<Mode> {
        Some(match state {
            "Start" | "End" => Mode::Idle,
            "GoTo" => Mode::GoTo,
            "Intercept" => Mode::Intercept,
            "Catch" => Mode::Catch,
            "Kick" => Mode::Kick,
            _ => return None,
        })
    }

    fn observation_names(&self) -> &'static [&'static str] {
        NAMES
    }

    fn scenario(&self, rng: &mut Rng) -> Scenario {
        let ball = loop {
            let p = Vector2::new(rng.uniform(-3.5, 3.5), rng.uniform(-2.5, 2.5));
            if p.norm() > 0.5 {
                break p;
            }
        };
        let speed = if rng.unit() < 0.2 {
            0.0
        } else {
            rng.uniform(0.3, 1.2)
        };
        let angle = rng.uniform(-std::f64::consts::PI, std::f64::consts::PI);
        Attacker::scenario_at(ball, speed, angle, rng.next_u64())
    }

    fn world(&self, scenario: &Scenario, gap: Gap) -> World {
        let physics = match gap {
            Gap::Tuning => PLANNING,
            Gap::Test => TEST_PHYSICS,
        };
        let ball = Ball {
            pos: scenario.ball,
            vel: scenario.ball_vel,
        };
        let robot = Robot {
            pos: Vector2::zeros(),
            vel: Vector2::zeros(),
            angle: 0.0,
            turn_rate: 0.0,
        };
        World {
            soccer: Soccer::new(physics, ball, robot, scenario.noise_seed),
            time_in_kick: 0.0,
            ended: false,
        }
    }

    fn observe(&self, world: &World, out: &mut [Value]) {
        let seen = world.soccer.perceived();
        out[0] = vec2(seen.ball.pos);
        out[1] = vec2(seen.ball.vel);
        out[2] = vec2(seen.robot.pos);
        out[3] = vec2(seen.robot.vel);
        out[4] = Value::Num(seen.robot.angle);
        out[5] = Value::Num(seen.robot.turn_rate);
        out[6] = vec2(Soccer::goal());
        // The break-beam is on the robot: no vision latency.
        out[7] = Value::Bool(world.soccer.held);
        out[8] = Value::Num(world.time_in_kick);
        out[9] = Value::Bool(world.soccer.kicked);
    }

    fn act(&self, world: &mut World, mode: Mode, entered: bool) {
        let seen = world.soccer.perceived();
        let (ball, robot) = (seen.ball, seen.robot);
        let held = world.soccer.held;
        let to_goal = (Soccer::goal() - ball.pos).normalize();
        let goal_angle = soccer::bearing(ball.pos, Soccer::goal());
        let command = match mode {
            Mode::Idle => {
                world.ended = world.soccer.tick > 0 && !world.soccer.kicked;
                Command::stop()
            }
            Mode::GoTo if held => Command {
                vel: Vector2::zeros(),
                turn_rate: soccer::turn_to(&robot, goal_angle),
                kick: false,
                dribble: true,
            },
            // GoTo and Intercept share the controller: aim at where the ball
            // will be and match its velocity (zero for a ball lying still).
            Mode::GoTo | Mode::Intercept => {
                let lead = (ball.pos - robot.pos).norm() / PLANNING.robot_speed;
                let future = soccer::predict(&ball, PLANNING.ball_friction, lead);
                let speed = ball.vel.norm();
                let future_speed = (speed - PLANNING.ball_friction * lead).max(0.0);
                let future_vel = if speed > 1e-9 {
                    ball.vel * (future_speed / speed)
                } else {
                    Vector2::zeros()
                };
                approach(&robot, future, future_vel, to_goal)
            }
            Mode::Catch => {
                // The point of the ball's path nearest the robot, a little
                // ahead of the ball.
                let speed = ball.vel.norm().max(1e-9);
                let dir = ball.vel / speed;
                let along = (robot.pos - ball.pos).dot(&dir).max(0.3);
                let meet = ball.pos + dir * along;
                Command {
                    vel: soccer::move_to(&robot, meet, Vector2::zeros()),
                    turn_rate: soccer::turn_to(&robot, soccer::bearing(robot.pos, ball.pos)),
                    kick: false,
                    dribble: true,
                }
            }
            // Drive through the ball's contact point, steering onto it.
            Mode::Kick => Command {
                vel: {
                    let through = ball.pos - to_goal * (REACH - 0.03) - robot.pos;
                    let distance = through.norm().max(1e-9);
                    through / distance * 0.7 + ball.vel
                },
                turn_rate: soccer::turn_to(&robot, goal_angle),
                kick: true,
                dribble: false,
            },
        };
        world.time_in_kick = match mode {
            Mode::Kick if !entered => world.time_in_kick + DT,
            _ => 0.0,
        };
        world.soccer.step(command);
    }

    fn outcome(&self, world: &World) -> Outcome {
        let s = &world.soccer;
        if s.scored {
            Outcome::Success
        } else if s.out || world.ended || (s.kicked && !s.held && s.ball.vel.norm() < 0.05) {
            Outcome::Failure
        } else {
            Outcome::Running
        }
    }

    fn max_ticks(&self) -> u64 {
        600
    }

    fn dt(&self) -> f64 {
        DT
    }
}

/// Get just behind a ball at `ball` moving with `vel` (as seen from the
/// goal, `to_goal` pointing from the ball to it), facing the goal.
fn approach(
    robot: &Robot,
    ball: Vector2<f64>,
    vel: Vector2<f64>,
    to_goal: Vector2<f64>,
) -> Command {
    let offset = robot.pos - ball;
    // Circle round a ball the robot is in front of, rather than through it.
    let in_front = offset.dot(&to_goal) > -0.05 && offset.norm() < 0.5;
    let target = if in_front {
        let side = Vector2::new(-to_goal.y, to_goal.x);
        let sign = if offset.dot(&side) >= 0.0 { 1.0 } else { -1.0 };
        ball + side * sign * 0.3 - to_goal * 0.15
    } else {
        // Onto the ball–goal line first, then in along it, so that the robot
        // arrives without sideways speed.
        let off_line = (offset - to_goal * offset.dot(&to_goal)).norm();
        ball - to_goal * (STANDOFF + 1.5 * off_line)
    };
    Command {
        vel: soccer::move_to(robot, target, vel),
        turn_rate: soccer::turn_to(robot, to_goal.y.atan2(to_goal.x)),
        kick: false,
        dribble: false,
    }
}
