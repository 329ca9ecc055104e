//! The small-size-league soccer world shared by the attacker and the
//! deflector: a ball under rolling friction, an omnidirectional robot with
//! velocity and acceleration limits, a kicker and a dribbler, a field and a
//! goal. Units are metres, seconds and radians; the field is 9 × 6 m with
//! the goal on the right (x = 4.5), as in RoboCup's Division B.
//!
//! The robot's perception runs through a delay line ([`Soccer::perceived`]):
//! controllers and the transition function both see the world as it was
//! `latency` ticks ago. Everything is deterministic; what differs between the
//! tuning world and the test world is in [`Physics`].

use std::collections::VecDeque;

use nalgebra::Vector2;

use crate::rng::Rng;

/// Seconds per tick (60 Hz, the rate of SSL vision).
pub const DT: f64 = 1.0 / 60.0;
pub const FIELD_HALF_LENGTH: f64 = 4.5;
pub const FIELD_HALF_WIDTH: f64 = 3.0;
pub const GOAL_HALF_WIDTH: f64 = 0.5;
pub const ROBOT_RADIUS: f64 = 0.09;
pub const BALL_RADIUS: f64 = 0.0215;
/// The kicker's half-width: a ball whose centre is within this of the
/// robot's axis, touching the front, is on the kicker.
pub const KICKER_HALF_WIDTH: f64 = 0.04;
/// Speed of a kicked ball relative to the robot.
pub const KICK_SPEED: f64 = 4.0;

/// The physical constants that differ between worlds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Physics {
    /// Rolling-friction deceleration of the ball (m/s²).
    pub ball_friction: f64,
    /// The robot's top speed (m/s) and acceleration (m/s²).
    pub robot_speed: f64,
    pub robot_accel: f64,
    /// The robot's top turn rate (rad/s) and angular acceleration (rad/s²).
    pub robot_turn_rate: f64,
    pub robot_turn_accel: f64,
    /// Perception delay, in ticks.
    pub latency: usize,
    /// What the robot's gyro adds to its true turn rate (rad/s): an
    /// uncalibrated bias, and the standard deviation of its noise.
    pub gyro_bias: f64,
    pub gyro_noise: f64,
}

/// What the controllers assume: the tuning world's robot, which is also the
/// world the baseline parameters were tuned in.
pub const PLANNING: Physics = Physics {
    ball_friction: 0.5,
    robot_speed: 2.0,
    robot_accel: 3.0,
    robot_turn_rate: 6.0,
    robot_turn_accel: 30.0,
    latency: 0,
    gyro_bias: 0.0,
    gyro_noise: 0.0,
};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ball {
    pub pos: Vector2<f64>,
    pub vel: Vector2<f64>,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Robot {
    pub pos: Vector2<f64>,
    pub vel: Vector2<f64>,
    pub angle: f64,
    pub turn_rate: f64,
}

impl Robot {
    pub fn heading(&self) -> Vector2<f64> {
        Vector2::new(self.angle.cos(), self.angle.sin())
    }

    /// `p` in the robot's frame: x forward, y to the left.
    pub fn local(&self, p: Vector2<f64>) -> Vector2<f64> {
        let d = p - self.pos;
        let (s, c) = self.angle.sin_cos();
        Vector2::new(c * d.x + s * d.y, -s * d.x + c * d.y)
    }

    /// Where a ball on the kicker sits.
    pub fn front(&self) -> Vector2<f64> {
        self.pos + self.heading() * (ROBOT_RADIUS + BALL_RADIUS)
    }
}

/// One perceived moment: what the robot's sensors report.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Snapshot {
    pub ball: Ball,
    pub robot: Robot,
}

/// The shared world: ball, one robot, the kicker and dribbler, the score.
#[derive(Clone, Debug)]
pub struct Soccer {
    pub physics: Physics,
    pub ball: Ball,
    pub robot: Robot,
    /// The ball sits on the dribbler and moves with the robot.
    pub held: bool,
    /// The kicker has fired this episode.
    pub kicked: bool,
    /// The ball crossed the goal line between the posts.
    pub scored: bool,
    /// The ball left the field elsewhere.
    pub out: bool,
    /// Ticks since the start.
    pub tick: u64,
    /// The last `latency + 1` perceived snapshots, oldest first.
    history: VecDeque<Snapshot>,
    /// The sensors' noise.
    rng: Rng,
}

/// What the robot's actuators are asked for in one tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Command {
    /// Desired velocity in the field frame.
    pub vel: Vector2<f64>,
    /// Desired turn rate.
    pub turn_rate: f64,
    /// Fire the kicker when the ball touches it this tick.
    pub kick: bool,
    /// The dribbler catches a ball that touches the front gently.
    pub dribble: bool,
}

impl Command {
    pub fn stop() -> Command {
        Command {
            vel: Vector2::zeros(),
            turn_rate: 0.0,
            kick: false,
            dribble: false,
        }
    }
}

impl Soccer {
    /// A world in which the sensors' noise is drawn from `seed`.
    pub fn new(physics: Physics, ball: Ball, robot: Robot, seed: u64) -> Soccer {
        let mut rng = Rng::new(seed);
        let mut snapshot = Snapshot { ball, robot };
        snapshot.robot.turn_rate = gyro(&physics, robot.turn_rate, &mut rng);
        Soccer {
            physics,
            ball,
            robot,
            held: false,
            kicked: false,
            scored: false,
            out: false,
            tick: 0,
            history: std::iter::repeat_n(snapshot, physics.latency + 1).collect(),
            rng,
        }
    }

    /// The world as the robot perceives it: `latency` ticks old, turn rate
    /// as the gyro reads it.
    pub fn perceived(&self) -> Snapshot {
        self.history.front().copied().unwrap_or(Snapshot {
            ball: self.ball,
            robot: self.robot,
        })
    }

    pub fn goal() -> Vector2<f64> {
        Vector2::new(FIELD_HALF_LENGTH, 0.0)
    }

    /// Advances one tick under `command`.
    pub fn step(&mut self, command: Command) {
        self.move_robot(command);
        self.move_ball(command);
        self.tick += 1;
        let mut seen = Snapshot {
            ball: self.ball,
            robot: self.robot,
        };
        seen.robot.turn_rate = gyro(&self.physics, self.robot.turn_rate, &mut self.rng);
        self.history.push_back(seen);
        while self.history.len() > self.physics.latency + 1 {
            self.history.pop_front();
        }
    }

    fn move_robot(&mut self, command: Command) {
        let p = self.physics;
        let mut desired = command.vel;
        if desired.norm() > p.robot_speed {
            desired *= p.robot_speed / desired.norm();
        }
        let mut dv = desired - self.robot.vel;
        let max_dv = p.robot_accel * DT;
        if dv.norm() > max_dv {
            dv *= max_dv / dv.norm();
        }
        self.robot.vel += dv;
        let desired_turn = command
            .turn_rate
            .clamp(-p.robot_turn_rate, p.robot_turn_rate);
        let max_dw = p.robot_turn_accel * DT;
        self.robot.turn_rate += (desired_turn - self.robot.turn_rate).clamp(-max_dw, max_dw);
        self.robot.pos += self.robot.vel * DT;
        self.robot.angle = srtr_core::eval::angle_mod(self.robot.angle + self.robot.turn_rate * DT);
        // The field's walls stop the robot.
        self.robot.pos.x = self
            .robot
            .pos
            .x
            .clamp(-FIELD_HALF_LENGTH, FIELD_HALF_LENGTH);
        self.robot.pos.y = self.robot.pos.y.clamp(-FIELD_HALF_WIDTH, FIELD_HALF_WIDTH);
    }

    fn move_ball(&mut self, command: Command) {
        if self.scored || self.out {
            return;
        }
        let robot = self.robot;
        let on_kicker = |ball: &Ball| {
            let local = robot.local(ball.pos);
            local.x > 0.0
                && local.x < ROBOT_RADIUS + BALL_RADIUS + 0.02
                && local.y.abs() < KICKER_HALF_WIDTH
        };
        if self.held {
            if command.kick {
                self.kick();
            } else if command.dribble {
                self.ball.pos = robot.front();
                self.ball.vel = robot.vel;
                return;
            } else {
                self.held = false;
            }
        }
        let previous = self.ball.pos;
        let speed = self.ball.vel.norm();
        if speed > 0.0 {
            let slowed = (speed - self.physics.ball_friction * DT).max(0.0);
            self.ball.vel *= slowed / speed;
        }
        self.ball.pos += self.ball.vel * DT;
        // Contact with the robot.
        let offset = self.ball.pos - robot.pos;
        let reach = ROBOT_RADIUS + BALL_RADIUS;
        if offset.norm() < reach {
            let normal = if offset.norm() > 1e-9 {
                offset / offset.norm()
            } else {
                robot.heading()
            };
            self.ball.pos = robot.pos + normal * reach;
            let relative = self.ball.vel - robot.vel;
            let closing = relative.dot(&normal);
            if on_kicker(&self.ball) && command.kick {
                self.kick();
            } else if on_kicker(&self.ball) && command.dribble && relative.norm() < 1.5 {
                self.held = true;
                self.ball.pos = robot.front();
                self.ball.vel = robot.vel;
            } else if closing < 0.0 {
                // A dead bounce: most of the closing speed is lost.
                self.ball.vel -= normal * closing * 1.3;
            }
        } else if command.kick && on_kicker(&self.ball) {
            self.kick();
        }
        self.check_lines(previous);
    }

    fn kick(&mut self) {
        self.held = false;
        self.kicked = true;
        self.ball.vel = self.robot.vel + self.robot.heading() * KICK_SPEED;
        self.ball.pos = self.robot.front() + self.robot.heading() * 0.005;
    }

    fn check_lines(&mut self, previous: Vector2<f64>) {
        let pos = self.ball.pos;
        if pos.x >= FIELD_HALF_LENGTH {
            // Where the path crossed the goal line.
            let f = (FIELD_HALF_LENGTH - previous.x) / (pos.x - previous.x).max(1e-12);
            let y = previous.y + f * (pos.y - previous.y);
            if y.abs() < GOAL_HALF_WIDTH {
                self.scored = true;
            } else {
                self.out = true;
            }
        } else if pos.x <= -FIELD_HALF_LENGTH || pos.y.abs() >= FIELD_HALF_WIDTH {
            self.out = true;
        }
    }
}

/// What the gyro reads for a true turn rate `rate`.
fn gyro(physics: &Physics, rate: f64, rng: &mut Rng) -> f64 {
    if physics.gyro_noise > 0.0 {
        rate + physics.gyro_bias + physics.gyro_noise * rng.normal()
    } else {
        rate + physics.gyro_bias
    }
}

/// A velocity that takes the robot to `target` as fast as the planning
/// model allows, arriving with `feedforward` (the target's own velocity).
pub fn move_to(robot: &Robot, target: Vector2<f64>, feedforward: Vector2<f64>) -> Vector2<f64> {
    let error = target - robot.pos;
    let distance = error.norm();
    if distance < 1e-9 {
        return feedforward;
    }
    // Time-optimal approach under the planned deceleration, linear near the
    // target so that it settles instead of chattering.
    let speed = (2.0 * PLANNING.robot_accel * distance)
        .sqrt()
        .min(8.0 * distance)
        .min(PLANNING.robot_speed);
    error / distance * speed + feedforward
}

/// A turn rate that turns the robot to `angle`, time-optimal under the
/// planned angular deceleration.
pub fn turn_to(robot: &Robot, angle: f64) -> f64 {
    let error = srtr_core::eval::angle_mod(angle - robot.angle);
    let rate = (2.0 * PLANNING.robot_turn_accel * error.abs())
        .sqrt()
        .min(10.0 * error.abs())
        .min(PLANNING.robot_turn_rate);
    rate * error.signum()
}

/// The angle of the vector from `from` to `to`.
pub fn bearing(from: Vector2<f64>, to: Vector2<f64>) -> f64 {
    let d = to - from;
    d.y.atan2(d.x)
}

/// Where a ball rolling under `friction` will be after `time` seconds.
pub fn predict(ball: &Ball, friction: f64, time: f64) -> Vector2<f64> {
    let speed = ball.vel.norm();
    if speed < 1e-9 {
        return ball.pos;
    }
    let stop = speed / friction;
    let t = time.min(stop);
    ball.pos + ball.vel / speed * (speed * t - 0.5 * friction * t * t)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn still_robot(x: f64, y: f64) -> Robot {
        Robot {
            pos: Vector2::new(x, y),
            vel: Vector2::zeros(),
            angle: 0.0,
            turn_rate: 0.0,
        }
    }

    #[test]
    fn a_kicked_ball_slows_down_and_stops() {
        let ball = Ball {
            pos: Vector2::new(-4.0, 2.5),
            vel: Vector2::new(2.0, 0.0),
        };
        let mut world = Soccer::new(PLANNING, ball, still_robot(-4.4, -2.9), 1);
        let mut last = world.ball.vel.norm();
        for _ in 0..600 {
            world.step(Command::stop());
            let speed = world.ball.vel.norm();
            assert!(speed <= last);
            last = speed;
        }
        assert_eq!(last, 0.0);
        // v² / 2μ = 4 m of rolling.
        assert!(
            (world.ball.pos.x - 0.0).abs() < 0.05,
            "{}",
            world.ball.pos.x
        );
    }

    #[test]
    fn the_robot_respects_its_speed_and_acceleration_limits() {
        let physics = Physics {
            latency: 3,
            ..PLANNING
        };
        let ball = Ball {
            pos: Vector2::new(4.0, 2.5),
            vel: Vector2::zeros(),
        };
        let mut world = Soccer::new(physics, ball, still_robot(-4.0, 0.0), 1);
        let mut previous = world.robot;
        for _ in 0..300 {
            world.step(Command {
                vel: Vector2::new(100.0, 0.0),
                turn_rate: 100.0,
                kick: false,
                dribble: false,
            });
            let robot = world.robot;
            assert!(robot.vel.norm() <= physics.robot_speed + 1e-9);
            assert!((robot.vel - previous.vel).norm() <= physics.robot_accel * DT + 1e-9);
            assert!(robot.turn_rate.abs() <= physics.robot_turn_rate + 1e-9);
            previous = robot;
        }
        assert!((world.robot.vel.norm() - physics.robot_speed).abs() < 1e-9);
    }

    #[test]
    fn perception_lags_by_the_latency() {
        let physics = Physics {
            latency: 4,
            ..PLANNING
        };
        let ball = Ball {
            pos: Vector2::new(0.0, 1.0),
            vel: Vector2::new(1.0, 0.0),
        };
        let mut world = Soccer::new(physics, ball, still_robot(-3.0, 0.0), 1);
        let mut positions = vec![world.ball.pos];
        for _ in 0..10 {
            world.step(Command::stop());
            positions.push(world.ball.pos);
        }
        assert_eq!(world.perceived().ball.pos, positions[10 - 4]);
    }

    #[test]
    fn a_ball_kicked_at_the_goal_scores() {
        let ball = Ball {
            pos: Vector2::new(2.0 + ROBOT_RADIUS + BALL_RADIUS, 0.0),
            vel: Vector2::zeros(),
        };
        let mut world = Soccer::new(PLANNING, ball, still_robot(2.0, 0.0), 1);
        world.step(Command {
            kick: true,
            ..Command::stop()
        });
        assert!(world.kicked);
        for _ in 0..120 {
            world.step(Command::stop());
        }
        assert!(world.scored && !world.out);
    }
}
