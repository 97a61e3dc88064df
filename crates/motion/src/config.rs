//! One enum over all scenario configurations, for callers that pick a scenario by name.

use serde::{Deserialize, Serialize};

use crate::error::MotionError;
use crate::scenario::{
    climate::ClimateConfig, cube::CubeConfig, mag_rotation::MagRotationConfig,
    static_pose::StaticConfig, turntable::TurntableConfig, walk::WalkConfig,
};
use crate::truth::Motion;

/// Any scenario's configuration; serialised with a `scenario = "<name>"` tag.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "scenario", rename_all = "kebab-case")]
pub enum ScenarioConfig {
    /// `static`.
    Static(StaticConfig),
    /// `cube`.
    Cube(CubeConfig),
    /// `turntable`.
    Turntable(TurntableConfig),
    /// `mag-rotation`.
    MagRotation(MagRotationConfig),
    /// `climate-chamber`.
    ClimateChamber(ClimateConfig),
    /// `walk`.
    Walk(WalkConfig),
}

impl ScenarioConfig {
    /// Names of all scenarios, in the order `basestation simulate --list` prints them.
    pub const NAMES: [&'static str; 6] = [
        "static",
        "cube",
        "turntable",
        "mag-rotation",
        "climate-chamber",
        "walk",
    ];

    /// The default configuration of the scenario called `name`.
    pub fn default_for(name: &str) -> Result<Self, MotionError> {
        Ok(match name {
            "static" => Self::Static(StaticConfig::default()),
            "cube" => Self::Cube(CubeConfig::default()),
            "turntable" => Self::Turntable(TurntableConfig::default()),
            "mag-rotation" => Self::MagRotation(MagRotationConfig::default()),
            "climate-chamber" => Self::ClimateChamber(ClimateConfig::default()),
            "walk" => Self::Walk(WalkConfig::default()),
            other => return Err(MotionError::UnknownScenario(other.to_owned())),
        })
    }

    /// The scenario's name.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Static(_) => "static",
            Self::Cube(_) => "cube",
            Self::Turntable(_) => "turntable",
            Self::MagRotation(_) => "mag-rotation",
            Self::ClimateChamber(_) => "climate-chamber",
            Self::Walk(_) => "walk",
        }
    }

    /// Validates the configuration and builds the motion, deterministically from `seed`.
    pub fn build(&self, seed: u64) -> Result<Box<dyn Motion>, MotionError> {
        Ok(match self {
            Self::Static(c) => Box::new(c.build(seed)?),
            Self::Cube(c) => Box::new(c.build(seed)?),
            Self::Turntable(c) => Box::new(c.build(seed)?),
            Self::MagRotation(c) => Box::new(c.build(seed)?),
            Self::ClimateChamber(c) => Box::new(c.build(seed)?),
            Self::Walk(c) => Box::new(c.build(seed)?),
        })
    }
}
