//! Prescribed wall motion (`[[wall]] motion = { kind = … }`): a translation of the wall's
//! shape by a displacement T(t) with its velocity and acceleration, evaluated exactly from the
//! motion's formula (no differencing). The field of a moving wall is read as φ(x − T(t)), its
//! normal unchanged; the wall's velocity enters the wall terms (see
//! [`crate::WallWeightBoundary`]).

use glam::Vec3;
use serde::{Deserialize, Serialize};

use crate::error::SolverError;

/// How a wall moves. Before `start` (s) the wall is at rest where the scene puts it; from
/// `start` on it moves by T(t), continuous at `start` (T(start) = 0).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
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
}

/// A wall's displacement, velocity and acceleration at one time (m, m/s, m/s²).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WallKinematics {
    /// T(t): where the wall's shape is, relative to the scene's placement.
    pub displacement: Vec3,
    /// dT/dt.
    pub velocity: Vec3,
    /// d²T/dt².
    pub acceleration: Vec3,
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
        let start = match *self {
            WallMotion::Oscillate {
                axis,
                amplitude,
                period,
                phase,
                start,
            } => {
                finite3("axis", axis)?;
                if Vec3::from(axis).length() < 1e-6 {
                    return Err(SolverError::invalid(
                        format!("{key}.axis"),
                        format!("{axis:?}"),
                        "must not be the zero vector",
                    ));
                }
                if !amplitude.is_finite() {
                    return Err(SolverError::invalid(
                        format!("{key}.amplitude"),
                        amplitude,
                        "must be finite (metres)",
                    ));
                }
                if !(period.is_finite() && period > 0.0) {
                    return Err(SolverError::invalid(
                        format!("{key}.period"),
                        period,
                        "must be > 0 (seconds)",
                    ));
                }
                if !phase.is_finite() {
                    return Err(SolverError::invalid(
                        format!("{key}.phase"),
                        phase,
                        "must be finite (radians)",
                    ));
                }
                start
            }
            WallMotion::Translate {
                velocity,
                acceleration,
                start,
            } => {
                finite3("velocity", velocity)?;
                finite3("acceleration", acceleration)?;
                start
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

    /// The displacement, velocity and acceleration at time `time` (s), in f64 and rounded to
    /// f32 at the end (a wall far along its path keeps sub-millimetre resolution).
    #[must_use]
    pub fn at(&self, time: f64) -> WallKinematics {
        let v3 = |a: [f32; 3]| glam::DVec3::new(f64::from(a[0]), f64::from(a[1]), f64::from(a[2]));
        let (d, v, a) = match *self {
            WallMotion::Oscillate {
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
                (
                    axis * (amplitude * (angle.sin() - phase.sin())),
                    axis * (amplitude * omega * angle.cos()),
                    axis * (-amplitude * omega * omega * angle.sin()),
                )
            }
            WallMotion::Translate {
                velocity,
                acceleration,
                start,
            } => {
                let tau = time - f64::from(start);
                if tau <= 0.0 {
                    return WallKinematics::default();
                }
                let (v0, a) = (v3(velocity), v3(acceleration));
                (v0 * tau + a * (0.5 * tau * tau), v0 + a * tau, a)
            }
        };
        WallKinematics {
            displacement: d.as_vec3(),
            velocity: v.as_vec3(),
            acceleration: a.as_vec3(),
        }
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
        for (m, key) in bad {
            let e = m
                .validate("wall[1].motion")
                .expect_err("invalid")
                .to_string();
            assert!(e.contains(key), "{e}");
        }
    }
}
