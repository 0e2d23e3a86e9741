//! Prescribed wall motion (`[[wall]] motion = { kind = … }`): a rigid motion of the wall's
//! shape — a translation T(t), or a rotation R(t) about a pivot — with its velocity and
//! acceleration, evaluated exactly from the motion's formula (no differencing). The field of a
//! moving wall is read in the wall's own frame, φ(x_rest) with x_rest = c + Rᵀ(x − c − T), its
//! normal rotated by R; the wall's velocity at the point, v + ω × r, enters the wall terms (see
//! [`crate::WallWeightBoundary`]).

use glam::{DVec3, Quat, Vec3};
use serde::{Deserialize, Serialize};

use crate::error::SolverError;

/// How a wall moves. Before `start` (s) the wall is at rest where the scene puts it; from
/// `start` on it moves by T(t), continuous at `start` (T(start) = 0).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum WallMotion {
    /// Harmonic translation along `axis` (normalised on use): T(t) = A (sin(ω τ + φ) − sin φ)
    /// axis, τ = t − start, ω = 2π/period; `amplitude` A in m, `period` in s, `phase` φ in
    /// radians (default 0: the wall starts at its full speed A ω, as a sloshing tank's or a
    /// piston wave maker's sinusoidal stroke does).
    Oscillate {
        /// Direction of the motion (any length but zero).
        axis: [f32; 3],
        /// Amplitude A, m.
        amplitude: f32,
        /// Period, s (> 0).
        period: f32,
        /// Phase φ, rad. Default 0.
        #[serde(default)]
        phase: f32,
        /// Start time, s (≥ 0). Default 0.
        #[serde(default)]
        start: f32,
    },
    /// Rotation about `axis` through `center`: the angle θ(τ) = Ω τ + A sin(2π τ / P),
    /// τ = t − start — a constant spin (`angular_velocity` Ω, rad/s: a mixer's paddle), an
    /// angular oscillation (`amplitude` A in rad with `period` P in s: a flap wave maker), or
    /// both. Right-handed about the normalised axis.
    Rotate {
        /// A point on the axis, m.
        center: [f32; 3],
        /// Direction of the axis (any length but zero).
        axis: [f32; 3],
        /// Ω, rad/s. Default 0.
        #[serde(default)]
        angular_velocity: f32,
        /// A, rad. Default 0.
        #[serde(default)]
        amplitude: f32,
        /// P, s (> 0 where A ≠ 0). Default 1.
        #[serde(default = "one_second")]
        period: f32,
        /// Start time, s (≥ 0). Default 0.
        #[serde(default)]
        start: f32,
    },
    /// Uniform or uniformly accelerated translation: T(t) = v τ + ½ a τ², τ = t − start.
    Translate {
        /// Velocity v at `start`, m/s. Default 0.
        #[serde(default)]
        velocity: [f32; 3],
        /// Constant acceleration a, m/s². Default 0.
        #[serde(default)]
        acceleration: [f32; 3],
        /// Start time, s (≥ 0). Default 0.
        #[serde(default)]
        start: f32,
    },
    /// Keyframes of the pose, interpolated: the pivot's translation by cubic Hermite
    /// segments with Catmull–Rom tangents (C¹: the velocity is continuous; 0 at the first and
    /// the last key, so the wall starts and ends at rest), the rotation about the pivot by
    /// spherical linear interpolation (a constant ω within each segment). The first key must be
    /// the scene's placement (translate and rotate 0); after the last key the wall holds it.
    Path {
        /// The pivot the rotations turn about, where the scene places it, m. Default 0.
        #[serde(default)]
        center: [f32; 3],
        /// At least two keys, their times strictly increasing.
        keys: Vec<PathKey>,
    },
}

/// One key of a [`WallMotion::Path`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PathKey {
    /// Time, s (≥ 0).
    pub time: f32,
    /// The pivot's translation, m. Default 0.
    #[serde(default)]
    pub translate: [f32; 3],
    /// The rotation about the pivot as a rotation vector (axis times angle, rad). Default 0.
    #[serde(default)]
    pub rotate: [f32; 3],
}

fn one_second() -> f32 {
    1.0
}

/// A wall's pose and its rates at one time: a point x0 of the wall as the scene places it is
/// at c + T + R (x0 − c), with the pivot c (the rotation's centre; 0 for translations).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WallKinematics {
    /// T(t), m: the pivot's displacement.
    pub displacement: Vec3,
    /// dT/dt, m/s.
    pub velocity: Vec3,
    /// d²T/dt², m/s².
    pub acceleration: Vec3,
    /// R(t) (identity for translations).
    pub rotation: Quat,
    /// ω, rad/s.
    pub angular_velocity: Vec3,
    /// dω/dt, rad/s².
    pub angular_acceleration: Vec3,
    /// c, m: the pivot where the scene places the wall.
    pub pivot: Vec3,
}

impl WallKinematics {
    /// Where the wall's point `rest` (as the scene places it) is now.
    #[must_use]
    pub fn to_world(&self, rest: Vec3) -> Vec3 {
        self.pivot + self.displacement + self.rotation * (rest - self.pivot)
    }

    /// The wall's point (as the scene places it) that is now at `x`.
    #[must_use]
    pub fn to_rest(&self, x: Vec3) -> Vec3 {
        self.pivot + self.rotation.inverse() * (x - self.pivot - self.displacement)
    }

    /// The wall's velocity at the point `x` (now): v + ω × r, r = x − (c + T), m/s.
    #[must_use]
    pub fn velocity_at(&self, x: Vec3) -> Vec3 {
        let r = x - self.pivot - self.displacement;
        self.velocity + self.angular_velocity.cross(r)
    }

    /// The wall's acceleration at the point `x` (now): a + α × r + ω × (ω × r), m/s².
    #[must_use]
    pub fn acceleration_at(&self, x: Vec3) -> Vec3 {
        let r = x - self.pivot - self.displacement;
        let w = self.angular_velocity;
        self.acceleration + self.angular_acceleration.cross(r) + w.cross(w.cross(r))
    }
}

impl WallMotion {
    /// Checks the motion's values; `key` names it in the error (e.g. `wall[2].motion`).
    ///
    /// # Errors
    /// [`SolverError::InvalidScene`] naming the key for a non-finite value, a zero axis, a
    /// period ≤ 0 or a negative start.
    pub fn validate(&self, key: &str) -> Result<(), SolverError> {
        let finite3 = |name: &str, v: [f32; 3]| {
            if v.iter().all(|c| c.is_finite()) {
                Ok(())
            } else {
                Err(SolverError::invalid(
                    format!("{key}.{name}"),
                    format!("{v:?}"),
                    "must be finite",
                ))
            }
        };
        let finite = |name: &str, value: f32, unit: &str| {
            if value.is_finite() {
                Ok(())
            } else {
                Err(SolverError::invalid(
                    format!("{key}.{name}"),
                    value,
                    format!("must be finite ({unit})"),
                ))
            }
        };
        let axis_of = |axis: [f32; 3]| {
            finite3("axis", axis)?;
            if Vec3::from(axis).length() < 1e-6 {
                return Err(SolverError::invalid(
                    format!("{key}.axis"),
                    format!("{axis:?}"),
                    "must not be the zero vector",
                ));
            }
            Ok(())
        };
        let period_of = |period: f32| {
            if period.is_finite() && period > 0.0 {
                Ok(())
            } else {
                Err(SolverError::invalid(
                    format!("{key}.period"),
                    period,
                    "must be > 0 (seconds)",
                ))
            }
        };
        let start = match self {
            &WallMotion::Oscillate {
                axis,
                amplitude,
                period,
                phase,
                start,
            } => {
                axis_of(axis)?;
                finite("amplitude", amplitude, "metres")?;
                period_of(period)?;
                finite("phase", phase, "radians")?;
                start
            }
            &WallMotion::Rotate {
                center,
                axis,
                angular_velocity,
                amplitude,
                period,
                start,
            } => {
                finite3("center", center)?;
                axis_of(axis)?;
                finite("angular_velocity", angular_velocity, "rad/s")?;
                finite("amplitude", amplitude, "radians")?;
                period_of(period)?;
                start
            }
            &WallMotion::Translate {
                velocity,
                acceleration,
                start,
            } => {
                finite3("velocity", velocity)?;
                finite3("acceleration", acceleration)?;
                start
            }
            WallMotion::Path { center, keys } => {
                finite3("center", *center)?;
                if keys.len() < 2 {
                    return Err(SolverError::invalid(
                        format!("{key}.keys"),
                        format!("{} keys", keys.len()),
                        "a path needs at least two keys",
                    ));
                }
                for (k, path_key) in keys.iter().enumerate() {
                    let name = format!("keys[{k}]");
                    finite3(&format!("{name}.translate"), path_key.translate)?;
                    finite3(&format!("{name}.rotate"), path_key.rotate)?;
                    let t = path_key.time;
                    let before = if k == 0 { 0.0 } else { keys[k - 1].time };
                    if !(t.is_finite() && t >= 0.0) || (k > 0 && t <= before) {
                        return Err(SolverError::invalid(
                            format!("{key}.{name}.time"),
                            t,
                            format!(
                                "key times must be ≥ 0 and strictly increasing (the key \
                                 before is at {before} s)"
                            ),
                        ));
                    }
                }
                if keys[0].translate != [0.0; 3] || keys[0].rotate != [0.0; 3] {
                    return Err(SolverError::invalid(
                        format!("{key}.keys[0]"),
                        format!(
                            "translate {:?}, rotate {:?}",
                            keys[0].translate, keys[0].rotate
                        ),
                        "the first key is the scene's placement: give it translate and rotate \
                         [0, 0, 0] (move the wall in the scene instead)",
                    ));
                }
                keys[0].time
            }
        };
        if !(start.is_finite() && start >= 0.0) {
            return Err(SolverError::invalid(
                format!("{key}.start"),
                start,
                "must be ≥ 0 (seconds)",
            ));
        }
        Ok(())
    }

    /// The pose and its rates at time `time` (s), in f64 and rounded to f32 at the end (a wall
    /// far along its path keeps sub-millimetre resolution).
    #[must_use]
    pub fn at(&self, time: f64) -> WallKinematics {
        let v3 = |a: [f32; 3]| DVec3::new(f64::from(a[0]), f64::from(a[1]), f64::from(a[2]));
        match self {
            &WallMotion::Oscillate {
                axis,
                amplitude,
                period,
                phase,
                start,
            } => {
                let tau = time - f64::from(start);
                if tau <= 0.0 {
                    return WallKinematics::default();
                }
                let axis = v3(axis).normalize();
                let (amplitude, phase) = (f64::from(amplitude), f64::from(phase));
                let omega = std::f64::consts::TAU / f64::from(period);
                let angle = omega * tau + phase;
                WallKinematics {
                    displacement: (axis * (amplitude * (angle.sin() - phase.sin()))).as_vec3(),
                    velocity: (axis * (amplitude * omega * angle.cos())).as_vec3(),
                    acceleration: (axis * (-amplitude * omega * omega * angle.sin())).as_vec3(),
                    ..WallKinematics::default()
                }
            }
            &WallMotion::Translate {
                velocity,
                acceleration,
                start,
            } => {
                let tau = time - f64::from(start);
                if tau <= 0.0 {
                    return WallKinematics::default();
                }
                let (v0, a) = (v3(velocity), v3(acceleration));
                WallKinematics {
                    displacement: (v0 * tau + a * (0.5 * tau * tau)).as_vec3(),
                    velocity: (v0 + a * tau).as_vec3(),
                    acceleration: a.as_vec3(),
                    ..WallKinematics::default()
                }
            }
            &WallMotion::Rotate {
                center,
                axis,
                angular_velocity,
                amplitude,
                period,
                start,
            } => {
                let pivot = Vec3::from(center);
                let tau = time - f64::from(start);
                if tau <= 0.0 {
                    return WallKinematics {
                        pivot,
                        ..WallKinematics::default()
                    };
                }
                let axis = v3(axis).normalize();
                let (spin, amplitude) = (f64::from(angular_velocity), f64::from(amplitude));
                let omega = std::f64::consts::TAU / f64::from(period);
                let angle = spin * tau + amplitude * (omega * tau).sin();
                let rate = spin + amplitude * omega * (omega * tau).cos();
                let rate_of_rate = -amplitude * omega * omega * (omega * tau).sin();
                WallKinematics {
                    rotation: glam::DQuat::from_axis_angle(axis, angle).as_quat(),
                    angular_velocity: (axis * rate).as_vec3(),
                    angular_acceleration: (axis * rate_of_rate).as_vec3(),
                    pivot,
                    ..WallKinematics::default()
                }
            }
            WallMotion::Path { center, keys } => path_at(Vec3::from(*center), keys, time),
        }
    }
}

/// [`WallMotion::Path`] at `time` (keys validated).
fn path_at(pivot: Vec3, keys: &[PathKey], time: f64) -> WallKinematics {
    let v3 = |a: [f32; 3]| DVec3::new(f64::from(a[0]), f64::from(a[1]), f64::from(a[2]));
    let times = |k: usize| f64::from(keys[k].time);
    let rotation = |k: usize| glam::DQuat::from_scaled_axis(v3(keys[k].rotate));
    let at_rest = WallKinematics {
        pivot,
        ..WallKinematics::default()
    };
    if keys.is_empty() || time <= times(0) {
        return at_rest;
    }
    let last = keys.len() - 1;
    if time >= times(last) {
        return WallKinematics {
            displacement: Vec3::from(keys[last].translate),
            rotation: rotation(last).as_quat(),
            ..at_rest
        };
    }
    let i = keys
        .partition_point(|k| f64::from(k.time) <= time)
        .saturating_sub(1)
        .min(last - 1);
    // Catmull–Rom tangents, 0 at the ends.
    let tangent = |k: usize| {
        if k == 0 || k == last {
            DVec3::ZERO
        } else {
            (v3(keys[k + 1].translate) - v3(keys[k - 1].translate)) / (times(k + 1) - times(k - 1))
        }
    };
    let h = times(i + 1) - times(i);
    let s = (time - times(i)) / h;
    let (p0, p1) = (v3(keys[i].translate), v3(keys[i + 1].translate));
    let (m0, m1) = (tangent(i) * h, tangent(i + 1) * h);
    let (s2, s3) = (s * s, s * s * s);
    let position = p0 * (2.0 * s3 - 3.0 * s2 + 1.0)
        + m0 * (s3 - 2.0 * s2 + s)
        + p1 * (-2.0 * s3 + 3.0 * s2)
        + m1 * (s3 - s2);
    let velocity = (p0 * (6.0 * s2 - 6.0 * s)
        + m0 * (3.0 * s2 - 4.0 * s + 1.0)
        + p1 * (-6.0 * s2 + 6.0 * s)
        + m1 * (3.0 * s2 - 2.0 * s))
        / h;
    let acceleration = (p0 * (12.0 * s - 6.0)
        + m0 * (6.0 * s - 4.0)
        + p1 * (-12.0 * s + 6.0)
        + m1 * (6.0 * s - 2.0))
        / (h * h);
    let (q0, q1) = (rotation(i), rotation(i + 1));
    // The segment's turn q1 q0⁻¹ at a constant rate, in the world frame.
    let turn = (q1 * q0.inverse()).to_scaled_axis();
    WallKinematics {
        displacement: position.as_vec3(),
        velocity: velocity.as_vec3(),
        acceleration: acceleration.as_vec3(),
        rotation: q0.slerp(q1, s).as_quat(),
        angular_velocity: (turn / h).as_vec3(),
        angular_acceleration: Vec3::ZERO,
        pivot,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn oscillate() -> WallMotion {
        WallMotion::Oscillate {
            axis: [2.0, 0.0, 0.0],
            amplitude: 0.05,
            period: 0.8,
            phase: 0.3,
            start: 0.1,
        }
    }

    /// The velocity and acceleration are the displacement's derivatives (central differences
    /// in f64 of the f32 results, to their rounding), the displacement is 0 at and before the
    /// start, and an oscillation is back at 0 after each whole period.
    #[test]
    fn kinematics_are_consistent() {
        let translate = WallMotion::Translate {
            velocity: [0.5, 0.0, -0.2],
            acceleration: [0.0, 2.943, 0.0],
            start: 0.0,
        };
        for m in [oscillate(), translate] {
            m.validate("wall[0].motion").expect("valid");
            for k in 1..40 {
                let t = 0.13 + 0.037 * f64::from(k);
                let h = 1e-4;
                let (a, b, c) = (m.at(t - h), m.at(t), m.at(t + h));
                let dv = (c.displacement - a.displacement).as_dvec3() / (2.0 * h);
                assert!((dv - b.velocity.as_dvec3()).length() < 2e-3, "{m:?} t {t}");
                let da = (c.velocity - a.velocity).as_dvec3() / (2.0 * h);
                assert!(
                    (da - b.acceleration.as_dvec3()).length() < 2e-2,
                    "{m:?} t {t}"
                );
            }
            assert_eq!(m.at(0.0).displacement, Vec3::ZERO);
        }
        let m = oscillate();
        assert_eq!(
            m.at(0.05),
            WallKinematics::default(),
            "at rest before the start"
        );
        assert!(
            m.at(0.1 + 2.4).displacement.length() < 1e-6,
            "three periods"
        );
        // Along the axis, normalised: x only, amplitude 0.05.
        let peak = (0..1000)
            .map(|k| m.at(0.1 + 0.0008 * f64::from(k)).displacement)
            .fold(0.0f32, |p, d| {
                assert!(d.y == 0.0 && d.z == 0.0);
                p.max(d.x.abs())
            });
        assert!(peak > 0.05 && peak < 0.1, "{peak}");
    }

    /// A rotation's pose maps the wall's points back and forth, and its velocity and
    /// acceleration at a point are the derivatives of that point's path.
    #[test]
    fn rotations_move_points_rigidly() {
        let m = WallMotion::Rotate {
            center: [0.3, 0.2, 0.05],
            axis: [0.0, 0.0, 2.0],
            angular_velocity: 3.0,
            amplitude: 0.4,
            period: 0.7,
            start: 0.05,
        };
        m.validate("wall[0].motion").expect("valid");
        let rest = Vec3::new(0.45, 0.1, 0.02);
        assert_eq!(m.at(0.0).to_world(rest), rest, "at rest before the start");
        for k in 1..30 {
            let t = 0.07 + 0.031 * f64::from(k);
            let h = 1e-4;
            let (a, b, c) = (m.at(t - h), m.at(t), m.at(t + h));
            let x = b.to_world(rest);
            assert!((b.to_rest(x) - rest).length() < 1e-6);
            // The distance to the pivot is kept: a rigid motion.
            let pivot = Vec3::new(0.3, 0.2, 0.05);
            assert!(((x - pivot).length() - (rest - pivot).length()).abs() < 1e-6);
            let dx = (c.to_world(rest) - a.to_world(rest)).as_dvec3() / (2.0 * h);
            assert!((dx - b.velocity_at(x).as_dvec3()).length() < 2e-3, "t {t}");
            // The second difference over a longer step (f32 positions).
            let h2 = 1e-2;
            let (a2, c2) = (m.at(t - h2), m.at(t + h2));
            let ddx = (c2.to_world(rest).as_dvec3() + a2.to_world(rest).as_dvec3()
                - x.as_dvec3() * 2.0)
                / (h2 * h2);
            assert!(
                (ddx - b.acceleration_at(x).as_dvec3()).length() < 0.05 * ddx.length().max(1.0),
                "t {t}: {ddx} vs {}",
                b.acceleration_at(x)
            );
        }
    }

    fn path() -> WallMotion {
        let key = |time: f32, translate: [f32; 3], rotate: [f32; 3]| PathKey {
            time,
            translate,
            rotate,
        };
        WallMotion::Path {
            center: [0.1, 0.0, 0.0],
            keys: vec![
                key(0.2, [0.0; 3], [0.0; 3]),
                key(0.6, [0.1, 0.02, 0.0], [0.0, 0.0, 0.3]),
                key(1.1, [0.15, 0.0, -0.05], [0.0, 0.2, 0.3]),
                key(1.5, [0.05, 0.0, 0.0], [0.0; 3]),
            ],
        }
    }

    /// A path passes through its keys, starts and ends at rest, is C¹ (no velocity jump at a
    /// key), its rates are the derivatives of a point's path, and it holds its last key.
    #[test]
    fn paths_interpolate_their_keys_smoothly() {
        let m = path();
        m.validate("wall[0].motion").expect("valid");
        let WallMotion::Path { keys, .. } = &m else {
            unreachable!()
        };
        for k in keys {
            let at = m.at(f64::from(k.time));
            assert!(
                (at.displacement - Vec3::from(k.translate)).length() < 1e-6,
                "{k:?}"
            );
            let turned = at.rotation * Vec3::X;
            let expected = Quat::from_scaled_axis(Vec3::from(k.rotate)) * Vec3::X;
            assert!((turned - expected).length() < 1e-5, "{k:?}");
        }
        assert_eq!(m.at(0.1), m.at(0.2), "at rest before the first key");
        assert!(m.at(0.2 + 1e-6).velocity.length() < 1e-4, "starts at rest");
        assert_eq!(m.at(2.0).velocity, Vec3::ZERO);
        assert_eq!(m.at(2.0).displacement, Vec3::new(0.05, 0.0, 0.0));
        for key_time in [0.6, 1.1] {
            let (before, after) = (m.at(key_time - 1e-6), m.at(key_time + 1e-6));
            assert!(
                (before.velocity - after.velocity).length() < 1e-3,
                "C¹ at {key_time}"
            );
        }
        let rest = Vec3::new(0.2, 0.05, 0.01);
        for k in 1..60 {
            let t = 0.2 + 0.0217 * f64::from(k);
            let h = 1e-4;
            let (a, b, c) = (m.at(t - h), m.at(t), m.at(t + h));
            let dx = (c.to_world(rest) - a.to_world(rest)).as_dvec3() / (2.0 * h);
            assert!(
                (dx - b.velocity_at(b.to_world(rest)).as_dvec3()).length() < 5e-3,
                "t {t}"
            );
            let dv = (c.velocity - a.velocity).as_dvec3() / (2.0 * h);
            assert!((dv - b.acceleration.as_dvec3()).length() < 0.02, "t {t}");
        }
    }

    #[test]
    fn bad_motions_name_their_key() {
        let bad = [
            (
                WallMotion::Oscillate {
                    axis: [0.0; 3],
                    amplitude: 0.1,
                    period: 1.0,
                    phase: 0.0,
                    start: 0.0,
                },
                "wall[1].motion.axis",
            ),
            (
                WallMotion::Oscillate {
                    axis: [1.0, 0.0, 0.0],
                    amplitude: 0.1,
                    period: 0.0,
                    phase: 0.0,
                    start: 0.0,
                },
                "wall[1].motion.period",
            ),
            (
                WallMotion::Translate {
                    velocity: [f32::NAN, 0.0, 0.0],
                    acceleration: [0.0; 3],
                    start: 0.0,
                },
                "wall[1].motion.velocity",
            ),
            (
                WallMotion::Translate {
                    velocity: [0.0; 3],
                    acceleration: [0.0; 3],
                    start: -1.0,
                },
                "wall[1].motion.start",
            ),
        ];
        let mut bad = bad.to_vec();
        let WallMotion::Path { center, mut keys } = path() else {
            unreachable!()
        };
        keys.swap(1, 2);
        bad.push((
            WallMotion::Path {
                center,
                keys: keys.clone(),
            },
            "wall[1].motion.keys[2].time",
        ));
        keys.swap(1, 2);
        keys[0].translate = [0.1, 0.0, 0.0];
        bad.push((WallMotion::Path { center, keys }, "wall[1].motion.keys[0]"));
        for (m, key) in bad {
            let e = m
                .validate("wall[1].motion")
                .expect_err("invalid")
                .to_string();
            assert!(e.contains(key), "{e}");
        }
    }
}
