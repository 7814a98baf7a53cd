//! The stored reference of the `shap` measurement: rows recorded under a shipped model, explained with
//! many more permutation pairs than any benchmarked setting uses ([`reference()`]), saved as a
//! [`StoredReference`] and checked against the model before it is used ([`reference_model`]).
//!
//! `swarmlens bench --what shap --write-reference DIR` makes one for the shipped pursuit prey actor
//! ([`make_reference`] with [`ReferenceSpec::default`]).

use crate::control::act_all;
use crate::error::{Error, Result};
use crate::explain::shap::{
    sha256_file, Attribution, Background, Explainer, Model, PermutationConfig, ReferenceMeta,
    StoredReference, DEFAULT_BACKGROUND_ROWS, REFERENCE_FORMAT,
};
use crate::policy::model::{Model as PolicyModel, TeamPolicy};
use crate::registry::{build, ControllerSpec, POLICY};
use crate::task::Env;
use crate::world::World;
use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

/// The seed of [`reference()`], kept apart from the seeds the explainers are benchmarked with (which
/// would otherwise share their first orderings with the reference and look more accurate than they are).
pub const REFERENCE_SEED: u64 = 0x5245_4645_5245_4e43;

/// A high-precision reference for the rows of `x`: antithetic permutation sampling with `pairs` pairs per
/// background row, seeded by [`REFERENCE_SEED`]. Compute it once (thousands of pairs in total per row)
/// and store it; its `std_err` says how precise it is.
pub fn reference<M: Model + ?Sized>(
    explainer: &Explainer<'_, M>,
    x: &[f32],
    pairs: usize,
) -> Result<Attribution> {
    explainer.permutation(
        x,
        &PermutationConfig {
            pairs: pairs as f64,
            block_rows: 1,
            seed: REFERENCE_SEED,
            stratified: false,
        },
    )
}

/// The observations of team `team` over `steps` steps of `world` under `model` (every team acting with
/// its policy, episode seed `seed`), masked as the team's policy is, stacked `[step][member][slot]`.
pub fn record_observations(
    world: &World,
    model: &PolicyModel,
    team: &str,
    steps: u64,
    seed: u64,
) -> Result<(Vec<f32>, Arc<TeamPolicy>)> {
    let mut env = Env::new(world, seed)?;
    let t = world
        .team_index(team)
        .ok_or_else(|| Error::Invalid(format!("the world has no team {team:?}")))?;
    let policy = model.for_team(&env, t)?;
    let mut ctls = build(
        &ControllerSpec::parse(POLICY)?,
        &env,
        seed,
        Some(model),
        None,
    )?;
    let (mut rec, mut obs, mut acts) =
        (Vec::new(), Vec::new(), vec![Vec::new(); world.teams.len()]);
    for _ in 0..steps {
        env.observe(t, &mut obs);
        policy.apply_mask(&mut obs);
        rec.extend_from_slice(&obs);
        act_all(&mut ctls, &mut env, &mut acts)?;
        let refs: Vec<&[f32]> = acts.iter().map(|v| v.as_slice()).collect();
        env.step(&refs)?;
    }
    Ok((rec, policy))
}

/// `background_rows` background rows and `rows` explained rows drawn together without replacement from
/// `data` (`inputs` values per row), so that no explained row is also a background row.
pub fn split_rows(
    data: &[f32],
    inputs: usize,
    background_rows: usize,
    rows: usize,
    seed: u64,
) -> Result<(Background, Vec<f32>)> {
    use rand::SeedableRng;
    let n = data.len() / inputs.max(1);
    if background_rows + rows > n || background_rows == 0 {
        crate::bail!(
            "{background_rows} background and {rows} explained rows from a recording of {n} rows"
        );
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let picked = rand::seq::index::sample(&mut rng, n, background_rows + rows).into_vec();
    let take = |idx: &[usize]| -> Vec<f32> {
        idx.iter()
            .flat_map(|&r| data[r * inputs..(r + 1) * inputs].iter().copied())
            .collect()
    };
    Ok((
        Background::new(take(&picked[..background_rows]), inputs)?,
        take(&picked[background_rows..]),
    ))
}

/// What [`make_reference`] explains and how precisely.
#[derive(Debug, Clone, PartialEq)]
pub struct ReferenceSpec {
    /// The model directory, relative to `root`.
    pub model: String,
    /// The world file, relative to `root`.
    pub world: String,
    /// The team whose actor is explained.
    pub team: String,
    /// Steps recorded (the paper's protocol: 500).
    pub record_steps: u64,
    /// Seed of the recorded episode.
    pub record_seed: u64,
    /// Seed of the draw of the rows.
    pub pick_seed: u64,
    /// Background rows.
    pub background_rows: usize,
    /// Explained rows.
    pub rows: usize,
    /// Antithetic pairs per background row and explained row.
    pub pairs: usize,
}

impl Default for ReferenceSpec {
    /// The shipped pursuit prey actor: 500 recorded steps of 50 prey, 100 background rows, 32 explained
    /// rows, 500 pairs per background row (50,000 antithetic pairs, 100,000 orderings, per explained row).
    fn default() -> Self {
        ReferenceSpec {
            model: "models/pursuit_open".into(),
            world: "worlds/pursuit_open.toml".into(),
            team: "prey".into(),
            record_steps: 500,
            record_seed: 1,
            pick_seed: 1,
            background_rows: DEFAULT_BACKGROUND_ROWS,
            rows: 32,
            pairs: 500,
        }
    }
}

/// Make the reference of `spec` (paths relative to `root`) and save it in `dir`; the record the command
/// line prints (`what`: `shap-reference`, the directory, the reference's metadata, rows and precision).
pub fn write_reference(root: &Path, spec: &ReferenceSpec, dir: &Path) -> Result<serde_json::Value> {
    let command = format!(
        "swarmlens bench --what shap --write-reference {} --reference-pairs {} --reference-rows {}",
        dir.display(),
        spec.pairs,
        spec.rows
    );
    let stored = make_reference(root, spec, command)?;
    stored.save(dir)?;
    Ok(
        serde_json::json!({"what": "shap-reference", "dir": dir.display().to_string(), "meta": stored.meta, "rows": stored.attribution.rows, "rms_value": stored.attribution.rms(), "rms_std_err": stored.attribution.rms_std_err()}),
    )
}

/// Record, draw and explain the rows of `spec` (paths relative to `root`) with [`reference()`]; `command`
/// is stored as the way to remake it.
pub fn make_reference(
    root: &Path,
    spec: &ReferenceSpec,
    command: String,
) -> Result<StoredReference> {
    let world = World::load(root.join(&spec.world))?;
    let model = PolicyModel::load(root.join(&spec.model))?;
    let (rec, policy) = record_observations(
        &world,
        &model,
        &spec.team,
        spec.record_steps,
        spec.record_seed,
    )?;
    let d = policy.obs_layout.len();
    let (background, rows) = split_rows(&rec, d, spec.background_rows, spec.rows, spec.pick_seed)?;
    let names = policy.obs_layout.names();
    let ex = Explainer::new(&policy.actor, &background)?.with_feature_names(names)?;
    let start = Instant::now();
    let attribution = reference(&ex, &rows, spec.pairs)?;
    let seconds = start.elapsed().as_secs_f64();
    let actor = actor_file(&model, &spec.team)?;
    Ok(StoredReference {
        meta: ReferenceMeta {
            format: REFERENCE_FORMAT.into(),
            model: spec.model.clone(),
            actor: actor.clone(),
            actor_sha256: sha256_file(root.join(&spec.model).join(&actor))?,
            world: spec.world.clone(),
            world_sha256: world.hash.clone(),
            team: spec.team.clone(),
            record_steps: spec.record_steps,
            record_seed: spec.record_seed,
            pick_seed: spec.pick_seed,
            pairs_per_background_row: spec.pairs,
            seed: REFERENCE_SEED,
            seconds,
            command,
            code_commit: crate::train::code_commit(),
        },
        background,
        rows,
        attribution,
    })
}

/// The actor file of `team` named by a model's `model.json`.
fn actor_file(model: &PolicyModel, team: &str) -> Result<String> {
    model.card["teams"][team]["actor"]
        .as_str()
        .map(str::to_string)
        .ok_or_else(|| {
            Error::input(
                model.dir.join("model.json"),
                format!("teams.{team}"),
                "actor",
                "missing",
            )
        })
}

/// The model a stored reference was made for, loaded from `root` after checking that its actor file is
/// unchanged (SHA-256) and that it reproduces the stored `f(x)` of every row and `E f`; the team's policy.
pub fn reference_model(
    root: &Path,
    dir: &Path,
    stored: &StoredReference,
) -> Result<Arc<TeamPolicy>> {
    let model_dir = root.join(&stored.meta.model);
    stored.check_model(model_dir.join(&stored.meta.actor), dir)?;
    let model = PolicyModel::load(&model_dir)?;
    let policy = model.team(&stored.meta.team).cloned().ok_or_else(|| {
        Error::input(
            dir.join("reference.json"),
            "reference",
            "team",
            format!("{} has no team {:?}", model_dir.display(), stored.meta.team),
        )
    })?;
    let ex = Explainer::new(&policy.actor, &stored.background)?;
    let fx = ex.forward(&stored.rows, stored.attribution.rows)?;
    let a = &stored.attribution;
    let worst = fx
        .iter()
        .zip(&a.f_x)
        .map(|(&y, &s)| (y as f64 - s).abs())
        .chain(
            ex.expected_value()
                .iter()
                .zip(&a.expected)
                .map(|(y, s)| (y - s).abs()),
        )
        .fold(0.0, f64::max);
    if worst > 1e-5 {
        return Err(Error::input(
            dir.join("reference.json"),
            "attribution",
            "f_x",
            format!(
                "the model's outputs on the stored rows differ from the stored ones by {worst:.2e}: remake the reference with `{}`",
                stored.meta.command
            ),
        ));
    }
    Ok(policy)
}
