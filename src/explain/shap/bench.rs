//! Speed and accuracy of the explainers against a high-precision Monte Carlo reference.

use super::reference::{sha256_file, ReferenceMeta, StoredReference, REFERENCE_FORMAT};
use super::{
    Attribution, Background, Explainer, KernelConfig, Method, Model, PermutationConfig,
    MAX_EXACT_PLAYERS,
};
use crate::error::Result;
use serde::Serialize;
use std::time::Instant;

/// The seed of [`reference()`], kept apart from the seeds the explainers are benchmarked with (which
/// would otherwise share their first orderings with the reference and look more accurate than they are).
pub const REFERENCE_SEED: u64 = 0x5245_4645_5245_4e43;

/// One explainer setting to measure.
#[derive(Debug, Clone, PartialEq)]
pub struct BenchCase {
    /// A label, e.g. `permutation pairs=2`.
    pub name: String,
    /// The explainer and its settings.
    pub method: Method,
}

/// Speed and error of one [`BenchCase`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BenchResult {
    /// The case's label.
    pub name: String,
    /// `exact`, `kernel`, `permutation`.
    pub method: String,
    /// Rows explained.
    pub rows: usize,
    /// Players per row.
    pub players: usize,
    /// Background rows.
    pub background_rows: usize,
    /// rayon threads the rows were spread over.
    pub threads: usize,
    /// Wall-clock seconds per explained row (all threads working).
    pub seconds_per_row: f64,
    /// CPU seconds of the whole process per explained row (Linux only, from `/proc/self/task/*/schedstat`;
    /// on a shared machine this is steadier than the wall clock).
    pub cpu_seconds_per_row: Option<f64>,
    /// Model rows evaluated per explained row.
    pub evaluations_per_row: f64,
    /// Root mean square error against the reference over all (row, feature, output) values.
    pub rmse: f64,
    /// `rmse` divided by the root mean square of the reference values.
    pub relative_rmse: f64,
    /// Largest absolute error.
    pub max_abs_error: f64,
    /// Root mean square standard error the explainer reported, if it reports one.
    pub rms_std_err: Option<f64>,
    /// Root mean square standard error of the reference itself (the floor of the measurable error).
    pub reference_rms_std_err: Option<f64>,
}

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

/// The cases of `swarmlens bench --what shap`: KernelSHAP at its default budget; the default permutation
/// sampler ([`PermutationConfig::default`]: [`super::DEFAULT_PAIRS`] pairs per background row, stratified
/// orderings); the same at 1.25 pairs with independent orderings (this project's earlier default); the
/// sampled design at 0.7 pairs per background row (fewer pairs than background rows, with the control
/// variate); the `shap` library's permutation explainer's design and budget (`max_evals = 500`:
/// `500 / (2 M + 1)` independent antithetic pairs, each on the whole background); and exact enumeration
/// when there are at most 12 players.
pub fn default_cases(players: usize) -> Vec<BenchCase> {
    let mut cases = vec![
        BenchCase {
            name: "kernel nsamples=2M+2048".into(),
            method: Method::Kernel(KernelConfig::default()),
        },
        BenchCase {
            name: format!("permutation default (pairs={})", super::DEFAULT_PAIRS),
            method: Method::Permutation(PermutationConfig::default()),
        },
        BenchCase {
            name: "permutation pairs=1.25 plain".into(),
            method: Method::Permutation(PermutationConfig::plain(1.25)),
        },
        BenchCase {
            name: "permutation pairs=0.7 sampled".into(),
            method: Method::Permutation(PermutationConfig::pairs(0.7)),
        },
    ];
    let shap_pairs = (500 / (2 * players + 1)).max(2);
    cases.push(BenchCase {
        name: format!("permutation pairs={shap_pairs} block_rows=all plain (shap max_evals=500)"),
        method: Method::Permutation(PermutationConfig {
            pairs: shap_pairs as f64,
            block_rows: usize::MAX,
            ..PermutationConfig::plain(1.0)
        }),
    });
    if players <= 12.min(MAX_EXACT_PLAYERS) {
        cases.push(BenchCase {
            name: "exact".into(),
            method: Method::Exact,
        });
    }
    cases
}

/// Explain the rows of `x` with every case, timing each and measuring its error against `reference`
/// (from [`reference()`] on the same explainer and rows).
pub fn bench<M: Model + ?Sized>(
    explainer: &Explainer<'_, M>,
    x: &[f32],
    reference: &Attribution,
    cases: &[BenchCase],
) -> Result<Vec<BenchResult>> {
    let scale = reference.rms();
    cases
        .iter()
        .map(|case| {
            let cpu_start = process_cpu_seconds();
            let start = Instant::now();
            let a = explainer.explain(x, &case.method)?;
            let seconds = start.elapsed().as_secs_f64();
            let cpu = cpu_start.zip(process_cpu_seconds()).map(|(a, b)| b - a);
            let rmse = a.rmse(reference)?;
            let rows = a.rows.max(1) as f64;
            Ok(BenchResult {
                name: case.name.clone(),
                method: case.method.name().into(),
                rows: a.rows,
                players: a.players,
                background_rows: explainer.background.rows(),
                threads: rayon::current_num_threads(),
                seconds_per_row: seconds / rows,
                cpu_seconds_per_row: cpu.map(|c| c / rows),
                evaluations_per_row: a.evaluations as f64 / rows,
                rmse,
                relative_rmse: if scale > 0.0 { rmse / scale } else { 0.0 },
                max_abs_error: a.max_abs_diff(reference)?,
                rms_std_err: a.rms_std_err(),
                reference_rms_std_err: reference.rms_std_err(),
            })
        })
        .collect()
}

/// CPU time of all the process's threads so far, where `/proc` tells it.
fn process_cpu_seconds() -> Option<f64> {
    let mut ns = 0u64;
    for entry in std::fs::read_dir("/proc/self/task").ok()? {
        let stat = std::fs::read_to_string(entry.ok()?.path().join("schedstat")).ok()?;
        ns += stat.split_whitespace().next()?.parse::<u64>().ok()?;
    }
    Some(ns as f64 * 1e-9)
}

/// The observations of team `team` over `steps` steps of `world` under `model` (every team acting with
/// its policy, episode seed `seed`), masked as the team's policy is, stacked `[step][member][slot]`.
pub fn record_observations(
    world: &crate::world::World,
    model: &crate::policy::model::Model,
    team: &str,
    steps: u64,
    seed: u64,
) -> Result<(Vec<f32>, std::sync::Arc<crate::policy::model::TeamPolicy>)> {
    use crate::error::Error;
    let mut env = crate::task::Env::new(world, seed)?;
    let t = world
        .team_index(team)
        .ok_or_else(|| Error::Invalid(format!("the world has no team {team:?}")))?;
    let policy = model.for_team(&env, t)?;
    let spec = crate::control::ControllerSpec::parse("policy")?;
    let mut ctls = crate::control::build(&spec, &env, seed, Some(model), None)?;
    let (mut rec, mut obs, mut acts) =
        (Vec::new(), Vec::new(), vec![Vec::new(); world.teams.len()]);
    for _ in 0..steps {
        env.observe(t, &mut obs);
        policy.apply_mask(&mut obs);
        rec.extend_from_slice(&obs);
        crate::control::act_all(&mut ctls, &mut env, &mut acts)?;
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
            background_rows: super::DEFAULT_BACKGROUND_ROWS,
            rows: 32,
            pairs: 500,
        }
    }
}

/// Record, draw and explain the rows of `spec` (paths relative to `root`) with [`reference()`]; `command`
/// is stored as the way to remake it.
pub fn make_reference(
    root: &std::path::Path,
    spec: &ReferenceSpec,
    command: String,
) -> Result<StoredReference> {
    let world = crate::world::World::load(root.join(&spec.world))?;
    let model = crate::policy::model::Model::load(root.join(&spec.model))?;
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
fn actor_file(model: &crate::policy::model::Model, team: &str) -> Result<String> {
    model.card["teams"][team]["actor"]
        .as_str()
        .map(str::to_string)
        .ok_or_else(|| {
            crate::error::Error::input(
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
    root: &std::path::Path,
    dir: &std::path::Path,
    stored: &StoredReference,
) -> Result<std::sync::Arc<crate::policy::model::TeamPolicy>> {
    let model_dir = root.join(&stored.meta.model);
    stored.check_model(model_dir.join(&stored.meta.actor), dir)?;
    let model = crate::policy::model::Model::load(&model_dir)?;
    let policy = model.team(&stored.meta.team).cloned().ok_or_else(|| {
        crate::error::Error::input(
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
        return Err(crate::error::Error::input(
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
