//! Worlds: an arena, the populations that live in it, the physics parameters, a seed, and the task's and
//! the dynamics' tables, read from a TOML world file.
//!
//! ```toml
//! seed = 7
//! [arena]
//! kind = "torus"        # or "walled" with half_width = 1.0, or "open" with half_width, half_height
//! size = 2.0            # side length L: the arena is [-L/2, L/2]^2
//! [physics]
//! dt = 0.1
//! [[population]]
//! name = "prey"
//! team = "prey"
//! robot = "../robots/prey.urdf"   # relative to the world file
//! count = 50
//! spawn = { kind = "uniform", min = [-1.0, -1.0], max = [1.0, 1.0] }
//! overrides = { max_speed = 0.5 }
//! ```
//!
//! Unknown keys anywhere are errors that name the key. Robot paths are resolved relative to the world file.
//! The `[task]` and `[dynamics]` tables are kept as data: the task module and the action filters parse
//! them (`crate::task::TaskSpec::of`, `crate::dynamics::DynamicsSpec::of`), so this module knows nothing
//! of either beyond the shape of their lists of typed entries ([`TAGGED_LISTS`]).

use crate::error::{Error, Result};
mod fit;
mod scale;

pub use fit::DISC_PACKING;

use crate::robot::{Robot, RobotOverrides, RobotSpec, Suggestion};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The arena's topology and size.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum Arena {
    /// A square `[-half_width, half_width]^2` closed by fixed wall colliders.
    Walled {
        /// Half the side length in m.
        half_width: f64,
    },
    /// A periodic square `[-size/2, size/2)^2`: bodies leaving one edge re-enter at the opposite one.
    Torus {
        /// Side length in m.
        size: f64,
    },
    /// A rectangle `[-half_width, half_width] x [-half_height, half_height]` without walls: robots start
    /// inside it and may leave it (a testbed's floor, whose rules count the exits).
    Open {
        /// Half the extent along x in m.
        half_width: f64,
        /// Half the extent along y in m.
        half_height: f64,
    },
}

impl Arena {
    /// Half the side length of the square arena; for an open rectangle the smaller half extent (the
    /// largest centred square inside it, where shapes are placed).
    pub fn half_width(&self) -> f64 {
        match *self {
            Arena::Walled { half_width } => half_width,
            Arena::Torus { size } => size / 2.0,
            Arena::Open {
                half_width,
                half_height,
            } => half_width.min(half_height),
        }
    }
    /// Half the extents along x and y (the same for the square arenas).
    pub fn half_extents(&self) -> [f64; 2] {
        match *self {
            Arena::Open {
                half_width,
                half_height,
            } => [half_width, half_height],
            _ => [self.half_width(); 2],
        }
    }
    /// Whether the arena is periodic.
    pub fn is_torus(&self) -> bool {
        matches!(self, Arena::Torus { .. })
    }
    /// The displacement from `a` to `b`: plain difference, or the minimum image on the torus.
    #[inline]
    pub fn delta(&self, a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
        let mut d = [b[0] - a[0], b[1] - a[1]];
        if let Arena::Torus { size } = *self {
            for c in &mut d {
                *c -= size * (*c / size).round();
            }
        }
        d
    }
    /// Distance between two points (minimum image on the torus).
    #[inline]
    pub fn distance(&self, a: [f64; 2], b: [f64; 2]) -> f64 {
        let d = self.delta(a, b);
        (d[0] * d[0] + d[1] * d[1]).sqrt()
    }
    /// Wrap a point into the arena on the torus (identity for walled and open arenas).
    #[inline]
    pub fn wrap(&self, p: [f64; 2]) -> [f64; 2] {
        match *self {
            Arena::Torus { size } => {
                let h = size / 2.0;
                let w = |x: f64| {
                    let y = (x + h).rem_euclid(size) - h;
                    if y >= h {
                        -h
                    } else {
                        y
                    }
                };
                [w(p[0]), w(p[1])]
            }
            Arena::Walled { .. } | Arena::Open { .. } => p,
        }
    }
}

/// Physics parameters of the Rapier world.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Physics {
    /// Time step in s (the tasks' step; actions are held for it).
    pub dt: f64,
    /// Rapier steps per time step (each of dt / substeps, the drive applied at each).
    pub substeps: usize,
    /// Rapier's `normalized_prediction_distance` in m: speculative contacts within it keep fast discs from
    /// passing through each other at dt 0.1 (Rapier's default 0.02 does not).
    pub prediction_distance: f64,
    /// Rapier solver iterations per step.
    pub solver_iterations: usize,
    /// Contact softness: natural frequency (Hz) of robot-robot contacts.
    pub contact_natural_frequency: f64,
    /// Contact softness: damping ratio of robot-robot contacts.
    pub contact_damping_ratio: f64,
    /// Contact softness against fixed bodies (walls): natural frequency (Hz).
    pub wall_natural_frequency: f64,
    /// Contact softness against fixed bodies (walls): damping ratio.
    pub wall_damping_ratio: f64,
    /// Maximum speed at which penetrations are pushed out, m/s.
    pub max_corrective_velocity: f64,
    /// Friction coefficient of every collider.
    pub friction: f64,
    /// Restitution coefficient of every collider.
    pub restitution: f64,
}

impl Default for Physics {
    fn default() -> Self {
        Physics {
            dt: 0.1,
            substeps: 1,
            prediction_distance: 0.2,
            solver_iterations: 4,
            contact_natural_frequency: 30.0,
            contact_damping_ratio: 10.0,
            wall_natural_frequency: 60.0,
            wall_damping_ratio: 10.0,
            max_corrective_velocity: 3.0,
            friction: 0.0,
            restitution: 0.0,
        }
    }
}

/// Where a population's robots start.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum Spawn {
    /// Uniform in the rectangle `[min, max]` (clipped to the arena), without overlaps.
    Uniform {
        /// Lower corner.
        min: [f64; 2],
        /// Upper corner.
        max: [f64; 2],
    },
    /// Gaussian around `center` with standard deviation `sigma` per axis, without overlaps.
    Cluster {
        /// Centre of the cluster.
        center: [f64; 2],
        /// Standard deviation per axis in m.
        sigma: f64,
    },
}

/// One population: `count` copies of a robot, in a team.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Population {
    /// Name (defaults to the team's).
    #[serde(default)]
    pub name: String,
    /// Team name; agents of a team share a policy.
    pub team: String,
    /// URDF file, relative to the world file.
    pub robot: PathBuf,
    /// Number of robots.
    pub count: usize,
    /// Where they start (default: uniform over the whole arena).
    #[serde(default)]
    pub spawn: Option<Spawn>,
    /// Initial heading in rad (default: uniform random).
    #[serde(default)]
    pub heading: Option<f64>,
    /// Smallest gap in m between a robot's disc and every robot placed before it at the start (default
    /// 0.005 m); a testbed that counts close robots needs them placed farther apart.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spacing: Option<f64>,
    /// Values overriding the URDF's.
    #[serde(default)]
    pub overrides: RobotOverrides,
}

/// The raw contents of a world file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WorldFile {
    /// Default seed of runs in this world.
    #[serde(default)]
    pub seed: u64,
    /// The arena.
    pub arena: Arena,
    /// Physics parameters.
    #[serde(default)]
    pub physics: Physics,
    /// The populations, in agent order.
    #[serde(default, rename = "population")]
    pub populations: Vec<Population>,
    /// The `[task]` table, as written (parsed by the task module).
    #[serde(default)]
    pub task: Option<toml::Table>,
    /// The `[dynamics]` table, as written (the action filters; parsed by the dynamics module).
    #[serde(default)]
    pub dynamics: Option<toml::Table>,
    /// Every length of the world multiplied by this factor (default 1): the arena, the spawn regions,
    /// the task's shape placement and radii; the observations are divided by it, so that a policy
    /// trained at factor 1 sees its own units ([`scale`]). `--scale-world` sets it to the radius ratio of
    /// swapped robots.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub length_scale: Option<f64>,
}

/// Robots to suggest for the values a population's robot lacks, by team (a model's robots).
pub type RobotSuggestions = BTreeMap<String, Robot>;

/// The lists of typed entries a world file has, each entry a table told apart by one key: the list's
/// dotted path and that key. `--set` addresses their entries by that key's value
/// (`dynamics.filter.shield.range=1.01`, `task.reward.difference=off`).
pub const TAGGED_LISTS: [(&str, &str); 4] = [
    ("dynamics.filter", "kind"),
    ("dynamics.actuator", "kind"),
    ("dynamics.sensor", "kind"),
    ("task.reward", "term"),
];

/// A population with its robot resolved.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ResolvedPopulation {
    /// The population as written.
    pub spec: Population,
    /// The robot description (URDF plus overrides, with sources).
    pub robot_spec: RobotSpec,
    /// The values the simulation uses.
    pub robot: Robot,
    /// Index of its team in [`World::teams`].
    pub team: usize,
}

/// A loaded, validated world.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct World {
    /// The file it came from (or `"<inline>"`).
    pub file: PathBuf,
    /// SHA-256 of the file's bytes, hex (identifies the exact world in benchmark output).
    pub hash: String,
    /// The raw contents.
    pub spec: WorldFile,
    /// Populations with resolved robots.
    pub populations: Vec<ResolvedPopulation>,
    /// Team names, in order of first appearance.
    pub teams: Vec<String>,
    /// The TOML text the world was read from, after any `--set` edits (empty for a world built from a
    /// parsed file): errors in the task's and the dynamics' tables are located in it.
    #[serde(skip)]
    pub text: String,
}

impl World {
    /// Load a world file (robot paths relative to it).
    pub fn load(path: impl AsRef<Path>) -> Result<World> {
        let path = path.as_ref();
        let text = crate::io::read_text(path)?;
        Self::from_str(&text, path)
    }

    /// Load a world file with settings overridden, each `KEY=VALUE` (`--set` on the command line): `KEY`
    /// a dotted path into the file's tables (`physics.dt`, `task.r_sense`; a number picks an entry of an
    /// array of tables, `population.0.count`), `VALUE` a TOML value (`1.01`, `true`, `"star"`,
    /// `[0.0, 1.0]`; a bare word is taken as a string). In a list of typed entries ([`TAGGED_LISTS`]) a
    /// name picks the entry of that kind, added when the list has none: `dynamics.filter.shield.range=1.01`
    /// adds or changes the shield, `dynamics.filter.shield=off` removes it (`=on` adds it with its
    /// defaults), `task.reward.difference.weight=0.5` the same for a reward term. A key must name a setting
    /// the file's format has, but the file need not set it. The world is then validated as if the file
    /// said so. Without overrides this is [`Self::load`]; with them the world's hash is that of the edited
    /// TOML.
    pub fn load_with(path: impl AsRef<Path>, sets: &[String]) -> Result<World> {
        Self::load_suggesting(path, sets, &RobotSuggestions::new())
    }

    /// [`Self::load_with`], where a robot that lacks values is refused with the `overrides` line that
    /// fills them from `suggest` (the robots of the model to be run, by team).
    pub fn load_suggesting(
        path: impl AsRef<Path>,
        sets: &[String],
        suggest: &RobotSuggestions,
    ) -> Result<World> {
        let path = path.as_ref();
        if sets.is_empty() {
            let text = crate::io::read_text(path)?;
            return Self::from_str_suggesting(&text, path, suggest);
        }
        let text = crate::io::read_text(path)?;
        let mut doc: toml::Table =
            toml::from_str(&text).map_err(|e| crate::io::toml_error(path, &text, &e))?;
        for set in sets {
            apply_set(&mut doc, set).map_err(|m| Error::input(path, "--set", set, m))?;
        }
        let edited = toml::to_string(&doc).map_err(|e| {
            Error::input(path, "--set", sets.join(" "), format!("cannot write: {e}"))
        })?;
        Self::from_str_suggesting(&edited, path, suggest)
    }

    /// Parse a world from TOML text; `path` names it in errors and anchors relative robot paths.
    pub fn from_str(text: &str, path: &Path) -> Result<World> {
        Self::from_str_suggesting(text, path, &RobotSuggestions::new())
    }

    fn from_str_suggesting(text: &str, path: &Path, suggest: &RobotSuggestions) -> Result<World> {
        let spec: WorldFile =
            toml::from_str(text).map_err(|e| crate::io::toml_error(path, text, &e))?;
        let hash = hex(&Sha256::digest(text.as_bytes()));
        let mut world = Self::from_spec_suggesting(spec, path, hash, suggest)?;
        world.text = text.to_string();
        Ok(world)
    }

    /// Validate a parsed world file and resolve its robots.
    pub fn from_spec(spec: WorldFile, path: &Path, hash: String) -> Result<World> {
        Self::from_spec_suggesting(spec, path, hash, &RobotSuggestions::new())
    }

    fn from_spec_suggesting(
        spec: WorldFile,
        path: &Path,
        hash: String,
        suggest: &RobotSuggestions,
    ) -> Result<World> {
        let bad = |ctx: &str, field: &str, msg: String| Error::input(path, ctx, field, msg);
        match spec.arena {
            Arena::Walled { half_width: h } if !(h.is_finite() && h > 0.0) => {
                return Err(bad(
                    "arena",
                    "half_width",
                    format!("must be finite and > 0, got {h}"),
                ))
            }
            Arena::Torus { size } if !(size.is_finite() && size > 0.0) => {
                return Err(bad(
                    "arena",
                    "size",
                    format!("must be finite and > 0, got {size}"),
                ))
            }
            Arena::Open {
                half_width,
                half_height,
            } => {
                for (field, v) in [("half_width", half_width), ("half_height", half_height)] {
                    if !(v.is_finite() && v > 0.0) {
                        return Err(bad(
                            "arena",
                            field,
                            format!("must be finite and > 0, got {v}"),
                        ));
                    }
                }
            }
            _ => {}
        }
        let ph = &spec.physics;
        for (field, v, min_excl) in [
            ("dt", ph.dt, 0.0),
            ("prediction_distance", ph.prediction_distance, -1e-300),
            (
                "contact_natural_frequency",
                ph.contact_natural_frequency,
                0.0,
            ),
            ("contact_damping_ratio", ph.contact_damping_ratio, -1e-300),
            ("wall_natural_frequency", ph.wall_natural_frequency, 0.0),
            ("wall_damping_ratio", ph.wall_damping_ratio, -1e-300),
            ("max_corrective_velocity", ph.max_corrective_velocity, 0.0),
            ("friction", ph.friction, -1e-300),
            ("restitution", ph.restitution, -1e-300),
        ] {
            if !(v.is_finite() && v > min_excl) {
                return Err(bad(
                    "physics",
                    field,
                    format!(
                        "must be finite and {}, got {v}",
                        if min_excl == 0.0 { "> 0" } else { ">= 0" }
                    ),
                ));
            }
        }
        // upper bounds: a step longer than a second moves a robot at its speed cap across much of an arena
        // between two looks, and restitution above 1 adds energy at every contact
        for (field, v, max) in [("dt", ph.dt, 1.0), ("restitution", ph.restitution, 1.0)] {
            if v > max {
                return Err(bad(
                    "physics",
                    field,
                    format!("must be at most {max}, got {v}"),
                ));
            }
        }
        if ph.substeps == 0 || ph.substeps > 64 {
            return Err(bad(
                "physics",
                "substeps",
                format!("must be in 1..=64, got {}", ph.substeps),
            ));
        }
        if ph.solver_iterations == 0 || ph.solver_iterations > 64 {
            return Err(bad(
                "physics",
                "solver_iterations",
                format!("must be in 1..=64, got {}", ph.solver_iterations),
            ));
        }
        if spec.populations.is_empty() {
            return Err(bad(
                "population",
                "count",
                "the world has no [[population]]: nothing to simulate".into(),
            ));
        }
        let k = spec.length_scale.unwrap_or(1.0);
        if !(k.is_finite() && k > 0.0) {
            return Err(bad(
                "length_scale",
                "length_scale",
                format!("must be finite and > 0, got {k}"),
            ));
        }
        // the task's drive, for the line that fills a robot's missing values
        let task_drive = match spec
            .task
            .as_ref()
            .and_then(|t| t.get("kind"))
            .and_then(|k| k.as_str())
        {
            Some("assembly") => Some(crate::robot::Drive::Holonomic),
            Some("pursuit") => Some(crate::robot::Drive::Unicycle),
            _ => None,
        };
        let base = path.parent().unwrap_or(Path::new("."));
        let mut teams: Vec<String> = Vec::new();
        let mut populations = Vec::new();
        for (i, p) in spec.populations.iter().enumerate() {
            let mut p = p.clone();
            if p.name.is_empty() {
                p.name = p.team.clone();
            }
            let ctx = format!("population {} ({})", i, p.name);
            if p.team.is_empty() {
                return Err(bad(&ctx, "team", "must not be empty".into()));
            }
            if p.count == 0 {
                return Err(bad(
                    &ctx,
                    "count",
                    "must be at least 1 (leave an empty population out)".into(),
                ));
            }
            if p.count > 100_000 {
                return Err(bad(
                    &ctx,
                    "count",
                    format!("at most 100000 robots, got {}", p.count),
                ));
            }
            if let Some(h) = p.heading {
                if !h.is_finite() {
                    return Err(bad(&ctx, "heading", format!("must be finite, got {h}")));
                }
            }
            if let Some(g) = p.spacing {
                if !(g.is_finite() && g >= 0.0) {
                    return Err(bad(
                        &ctx,
                        "spacing",
                        format!("must be finite and >= 0, got {g}"),
                    ));
                }
            }
            let spawn_ok = match &p.spawn {
                Some(Spawn::Uniform { min, max }) => {
                    min.iter().chain(max).all(|v| v.is_finite())
                        && min[0] <= max[0]
                        && min[1] <= max[1]
                }
                Some(Spawn::Cluster { center, sigma }) => {
                    center.iter().all(|v| v.is_finite()) && sigma.is_finite() && *sigma >= 0.0
                }
                None => true,
            };
            if !spawn_ok {
                return Err(bad(
                    &ctx,
                    "spawn",
                    format!(
                        "needs finite values, min <= max and sigma >= 0, got {:?}",
                        p.spawn
                    ),
                ));
            }
            let robot_path = if p.robot.is_absolute() {
                p.robot.clone()
            } else {
                base.join(&p.robot)
            };
            let robot_spec = RobotSpec::from_urdf_file(robot_path)?.with_overrides(&p.overrides);
            let robot = robot_spec.resolve_suggesting(
                &format!("{} {}", path.display(), ctx),
                &p.overrides,
                &Suggestion {
                    robot: suggest.get(&p.team).copied(),
                    drive: task_drive,
                },
            )?;
            let team = match teams.iter().position(|t| *t == p.team) {
                Some(t) => t,
                None => {
                    teams.push(p.team.clone());
                    teams.len() - 1
                }
            };
            populations.push(ResolvedPopulation {
                spec: p,
                robot_spec,
                robot,
                team,
            });
        }
        let mut world = World {
            file: path.to_path_buf(),
            hash,
            spec,
            populations,
            teams,
            text: String::new(),
        };
        if k != 1.0 {
            world.scale_lengths(k);
        }
        Ok(world)
    }

    /// The factor every length of the world was multiplied by (`length_scale`, default 1).
    pub fn length_scale(&self) -> f64 {
        self.spec.length_scale.unwrap_or(1.0)
    }

    /// The robot of each team (its first population's), by team name: what a model card records as
    /// `robots`.
    pub fn team_robots(&self) -> RobotSuggestions {
        let mut out = RobotSuggestions::new();
        for p in &self.populations {
            out.entry(p.spec.team.clone()).or_insert(p.robot);
        }
        out
    }

    /// The arena.
    pub fn arena(&self) -> Arena {
        self.spec.arena
    }

    /// Total number of robots.
    pub fn agent_count(&self) -> usize {
        self.populations.iter().map(|p| p.spec.count).sum()
    }

    /// Index of the team called `name`.
    pub fn team_index(&self, name: &str) -> Option<usize> {
        self.teams.iter().position(|t| t == name)
    }

    /// Scale the maximum force (thrust) and speed cap of team `team`'s robots together by `ratio` (their
    /// terminal speed, thrust / drag, scales with it).
    pub fn scale_team_speed(&mut self, team: &str, ratio: f64) {
        for p in &mut self.populations {
            if p.spec.team == team {
                p.robot.max_force *= ratio;
                p.robot.max_speed *= ratio;
            }
        }
    }

    /// Set the size of team `team` to `count` robots (its first population takes them all, the others none).
    pub fn set_team_count(&mut self, team: &str, count: usize) -> Result<()> {
        let mut first = true;
        for p in &mut self.populations {
            if p.spec.team == team {
                p.spec.count = if first { count } else { 0 };
                first = false;
            }
        }
        if first {
            return Err(Error::input(
                &self.file,
                "populations",
                "team",
                format!("no team {team:?}"),
            ));
        }
        Ok(())
    }

    /// A copy of this world without the populations of team `team` (e.g. the predators removed).
    pub fn without_team(&self, team: &str) -> World {
        let mut spec = self.spec.clone();
        spec.populations.retain(|p| p.team != team);
        let mut w = self.clone();
        w.spec = spec;
        w.populations.retain(|p| p.spec.team != team);
        w.teams.retain(|t| t != team);
        for p in &mut w.populations {
            p.team = w.teams.iter().position(|t| *t == p.spec.team).unwrap_or(0);
        }
        w
    }
}

/// Apply one `KEY=VALUE` override of [`World::load_with`] to a parsed world file.
fn apply_set(doc: &mut toml::Table, set: &str) -> std::result::Result<(), String> {
    let (key, value) = set
        .split_once('=')
        .ok_or_else(|| "expected KEY=VALUE, e.g. dynamics.filter.shield.range=1.01".to_string())?;
    let (key, value) = (key.trim(), value.trim());
    let value = match toml::from_str::<toml::Table>(&format!("v = {value}")) {
        Ok(mut t) => t.remove("v").unwrap_or(toml::Value::String(value.into())),
        Err(_) => toml::Value::String(value.into()),
    };
    let parts: Vec<&str> = key.split('.').collect();
    if parts.iter().any(|p| p.is_empty()) {
        return Err(format!("{key:?} is not a dotted key"));
    }
    set_at(doc, &parts, value, "")
}

/// The key that tells the entries of the list at the dotted path `path` apart, if it is a tagged list.
fn tag_of(path: &str) -> Option<&'static str> {
    TAGGED_LISTS
        .iter()
        .find(|(p, _)| *p == path)
        .map(|(_, tag)| *tag)
}

/// Set `value` at the dotted path `parts` below `table`, whose own path is `prefix`.
fn set_at(
    table: &mut toml::Table,
    parts: &[&str],
    value: toml::Value,
    prefix: &str,
) -> std::result::Result<(), String> {
    let Some((&first, rest)) = parts.split_first() else {
        return Err("empty key".into());
    };
    let here = if prefix.is_empty() {
        first.to_string()
    } else {
        format!("{prefix}.{first}")
    };
    if rest.is_empty() {
        table.insert(first.to_string(), value);
        return Ok(());
    }
    let tag = tag_of(&here);
    if !table.contains_key(first) && rest[0].parse::<usize>().is_ok() {
        return Err(format!("the file has no {here:?} list"));
    }
    // a table the file leaves to its defaults is created (an unknown one is refused when the world is
    // read); so is a tagged list
    let entry = table.entry(first.to_string()).or_insert_with(|| match tag {
        Some(_) => toml::Value::Array(Vec::new()),
        None => toml::Value::Table(toml::Table::new()),
    });
    match entry {
        toml::Value::Table(t) => set_at(t, rest, value, &here),
        toml::Value::Array(items) => match (rest[0].parse::<usize>(), tag) {
            (Ok(i), _) => {
                let n = items.len();
                let item = items
                    .get_mut(i)
                    .ok_or_else(|| format!("{here:?} has {n} entries, no index {i}"))?;
                let t = item
                    .as_table_mut()
                    .ok_or_else(|| format!("{here}.{i} is not a table"))?;
                if rest.len() < 2 {
                    return Err(format!("{here}.{i} needs a key after it"));
                }
                set_at(t, &rest[1..], value, &format!("{here}.{i}"))
            }
            (Err(_), Some(tag)) => set_tagged(items, tag, rest, value, &here),
            (Err(_), None) => Err(format!("{here:?} is a list: give an index, {here}.0.KEY")),
        },
        _ => Err(format!("{here:?} is not a table")),
    }
}

/// `--set` into the tagged list `items` at `here` whose entries `tag` tells apart: `rest[0]` names the
/// entry, then a key below it, or nothing with the value `off` (remove it) or `on` (add it).
fn set_tagged(
    items: &mut Vec<toml::Value>,
    tag: &str,
    rest: &[&str],
    value: toml::Value,
    here: &str,
) -> std::result::Result<(), String> {
    let name = rest[0];
    let pos = items
        .iter()
        .position(|e| e.get(tag).and_then(|v| v.as_str()) == Some(name));
    let kinds = || {
        let k: Vec<&str> = items
            .iter()
            .filter_map(|e| e.get(tag).and_then(|v| v.as_str()))
            .collect();
        if k.is_empty() {
            "none".to_string()
        } else {
            k.join(", ")
        }
    };
    if rest.len() == 1 {
        return match (value.as_str(), pos) {
            (Some("off"), Some(k)) => {
                items.remove(k);
                Ok(())
            }
            (Some("off"), None) => Err(format!(
                "{here} has no entry with {tag} = {name:?} to remove (entries: {})",
                kinds()
            )),
            (Some("on"), Some(_)) => Ok(()),
            (Some("on"), None) => {
                let mut t = toml::Table::new();
                t.insert(tag.to_string(), toml::Value::String(name.to_string()));
                items.push(toml::Value::Table(t));
                Ok(())
            }
            _ => Err(format!(
                "{here}.{name} takes on or off, or a key after it ({here}.{name}.KEY=VALUE)"
            )),
        };
    }
    let k = match pos {
        Some(k) => k,
        None => {
            let mut t = toml::Table::new();
            t.insert(tag.to_string(), toml::Value::String(name.to_string()));
            items.push(toml::Value::Table(t));
            items.len() - 1
        }
    };
    let t = items[k]
        .as_table_mut()
        .ok_or_else(|| format!("{here}.{name} is not a table"))?;
    set_at(t, &rest[1..], value, &format!("{here}.{name}"))
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}
