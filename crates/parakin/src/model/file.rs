//! The robot file (docs/formats.md#robot-file): serde form, parsing with one-line errors, and writing.

use crate::error::{ModelError, Place, SyntaxError};
use crate::syntax::tagged_tables::toml_fault;
use serde::{Deserialize, Serialize};

use super::robot::{Elbow, Leg, LegDynamics, PlatformDynamics, Robot};
use crate::error::{Error, Result};
use crate::math::{Pose, Vector2};

/// One `[\[leg\]]` table of a robot file. Optional dynamics keys default to the `paper` values.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct LegEntry {
    /// A_i \[m\].
    #[serde(deserialize_with = "crate::syntax::arrays::array")]
    pub base: [f64; 2],
    /// b_i \[m\], platform coordinates.
    #[serde(deserialize_with = "crate::syntax::arrays::array")]
    pub platform: [f64; 2],
    /// l1 \[m\].
    pub proximal: f64,
    /// l2 \[m\].
    pub distal: f64,
    /// +1 or -1.
    pub elbow: i64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub proximal_mass: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub proximal_com: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub proximal_inertia: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub distal_mass: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub distal_com: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub distal_inertia: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rotor_inertia: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub friction: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub torque_limit: Option<f64>,
    /// Backlash between motor and arm in the simulated plant \[rad\] (default 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub backlash: Option<f64>,
    /// The encoder's zero offset \[rad\]: the encoder reads q + offset (default 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub encoder_offset: Option<f64>,
}

/// The `[platform]` table of a robot file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlatformEntry {
    /// Platform mass \[kg\] (default 2.0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mass: Option<f64>,
    /// Inertia about the centre of mass \[kg m^2\] (default 0.02).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub inertia: Option<f64>,
    /// Centre of mass, platform coordinates \[m\] (default E).
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "crate::syntax::arrays::option"
    )]
    pub com: Option<[f64; 2]>,
    /// A pose `[x, y, psi]` where the robot assembles.
    #[serde(deserialize_with = "crate::syntax::arrays::array")]
    pub home: [f64; 3],
}

/// A robot file as written on disk (docs/formats.md#robot-file).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotFile {
    /// The robot's name.
    pub name: String,
    /// In-plane gravity \[m/s^2\] (default (0, 0)).
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "crate::syntax::arrays::option"
    )]
    pub gravity: Option<[f64; 2]>,
    /// The legs, at least three.
    pub leg: Vec<LegEntry>,
    /// The platform.
    pub platform: PlatformEntry,
}

/// Line and column (1-based) of byte `offset` in `text`.
fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.rfind('\n').map_or(before.len(), |p| before.len() - p - 1) + 1;
    (line, col)
}

impl Robot {
    /// Parses and validates a robot file's text. Errors are one line; syntax and shape errors carry
    /// the line and column.
    pub fn from_toml_str(text: &str) -> Result<Self> {
        let file: RobotFile = toml::from_str(text).map_err(|e| {
            let place = e.span().map(|span| {
                let (line, column) = line_col(text, span.start);
                Place::LineColumn { line, column }
            });
            Error::Model(ModelError::RobotFile(Box::new(SyntaxError { place, fault: toml_fault(&e) })))
        })?;
        Self::from_file(&file)
    }

    /// Builds and validates a robot from its file form.
    pub fn from_file(file: &RobotFile) -> Result<Self> {
        let d = LegDynamics::default();
        let legs = file
            .leg
            .iter()
            .enumerate()
            .map(|(i, l)| {
                let Some(elbow) = Elbow::from_int(l.elbow) else {
                    return Err(Error::Model(ModelError::Elbow { leg: i + 1, value: l.elbow }));
                };
                Ok(Leg {
                    base: Vector2::from(l.base),
                    platform: Vector2::from(l.platform),
                    proximal: l.proximal,
                    distal: l.distal,
                    elbow,
                    encoder_offset: l.encoder_offset.unwrap_or(0.0),
                    dynamics: LegDynamics {
                        proximal_mass: l.proximal_mass.unwrap_or(d.proximal_mass),
                        proximal_com: l.proximal_com.unwrap_or(0.5 * l.proximal),
                        proximal_inertia: l.proximal_inertia.unwrap_or(d.proximal_inertia),
                        distal_mass: l.distal_mass.unwrap_or(d.distal_mass),
                        distal_com: l.distal_com.unwrap_or(0.5 * l.distal),
                        distal_inertia: l.distal_inertia.unwrap_or(d.distal_inertia),
                        rotor_inertia: l.rotor_inertia.unwrap_or(d.rotor_inertia),
                        friction: l.friction.unwrap_or(d.friction),
                        torque_limit: l.torque_limit.unwrap_or(d.torque_limit),
                        backlash: l.backlash.unwrap_or(0.0),
                    },
                })
            })
            .collect::<Result<Vec<_>>>()?;
        let p = PlatformDynamics::default();
        let platform = PlatformDynamics {
            mass: file.platform.mass.unwrap_or(p.mass),
            inertia: file.platform.inertia.unwrap_or(p.inertia),
            com: file.platform.com.map_or(p.com, Vector2::from),
        };
        Robot::new(
            file.name.clone(),
            file.gravity.map_or(Vector2::zeros(), Vector2::from),
            legs,
            platform,
            Pose::from(file.platform.home),
        )
    }

    /// The robot in its file form, with every optional key written out (`encoder_offset` where it
    /// is not zero).
    #[must_use]
    pub fn to_file(&self) -> RobotFile {
        RobotFile {
            name: self.name().to_string(),
            gravity: Some([self.gravity().x, self.gravity().y]),
            leg: self
                .legs()
                .iter()
                .map(|l| LegEntry {
                    base: [l.base.x, l.base.y],
                    platform: [l.platform.x, l.platform.y],
                    proximal: l.proximal,
                    distal: l.distal,
                    elbow: l.elbow.to_int(),
                    proximal_mass: Some(l.dynamics.proximal_mass),
                    proximal_com: Some(l.dynamics.proximal_com),
                    proximal_inertia: Some(l.dynamics.proximal_inertia),
                    distal_mass: Some(l.dynamics.distal_mass),
                    distal_com: Some(l.dynamics.distal_com),
                    distal_inertia: Some(l.dynamics.distal_inertia),
                    rotor_inertia: Some(l.dynamics.rotor_inertia),
                    friction: Some(l.dynamics.friction),
                    torque_limit: Some(l.dynamics.torque_limit),
                    // written only where it is not zero, as the encoder offset
                    backlash: (l.dynamics.backlash != 0.0).then_some(l.dynamics.backlash),
                    // written only where it is not zero, so a robot without offsets reads as before
                    encoder_offset: (l.encoder_offset != 0.0).then_some(l.encoder_offset),
                })
                .collect(),
            platform: PlatformEntry {
                mass: Some(self.platform().mass),
                inertia: Some(self.platform().inertia),
                com: Some([self.platform().com.x, self.platform().com.y]),
                home: [self.home().x, self.home().y, self.home().z],
            },
        }
    }

    /// The robot as robot-file text (docs/formats.md#robot-file); [`Robot::from_toml_str`] reads it back to an equal robot.
    #[must_use]
    pub fn to_toml(&self) -> String {
        // Serialising plain numbers and strings cannot fail.
        toml::to_string(&self.to_file()).unwrap_or_default()
    }
}
