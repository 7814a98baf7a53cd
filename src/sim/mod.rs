//! The simulation: a Rapier world with one dynamic disc per robot, fixed walls or a torus seam, the
//! robots' drives, and the contacts each step produced.
//!
//! Rapier does every robot-robot and robot-wall contact force; nothing here adds springs. The drives are
//! integrated by us (explicitly, as the reference code does) into the velocity Rapier then resolves:
//! - holonomic: `v += (f - c v) h / m` with `f = max_force * clamp(a, -1, 1)` per component (a box);
//! - unicycle: `theta += max_turn_rate * clamp(a_R) * h`, then `v += (T h_dir - c v) h / m` with the thrust
//!   `T = max_force * (clamp(a_F) + 1) / 2` along the new heading;
//!
//! then each velocity component is clipped at `max_speed` (before and after Rapier's step), as in the reference
//! code. `h = dt / substeps`. Rotations of the bodies are locked: the heading is our state, not Rapier's.
//!
//! The velocity drives track their command exactly, with the integration order of the Robotarium
//! simulator's `step()` (position with the old heading, then the heading):
//! - unicycle_velocity: `v = max_speed clamp(a_v)`, `omega = max_turn_rate clamp(a_omega)`; the body moves
//!   at `v (cos theta, sin theta)` for `h`, then `theta += omega h`;
//! - holonomic_velocity: the body moves at `max_speed (clamp(a_x), clamp(a_y))`, then
//!   `theta += max_turn_rate clamp(a_omega) h`.
//!
//! Their bodies stay dynamic: the command is the body's velocity at the start of every substep (a velocity
//! target) and Rapier's solver changes it only where a contact needs it, so velocity robots collide with
//! each other, with force robots and with walls like every robot. (Kinematic bodies would not do: Rapier
//! computes no contact forces between two kinematic bodies or a kinematic and a fixed one, so two velocity
//! robots would pass through each other and through the walls.) Without contacts the motion is the
//! kinematic update, to Rapier's f32 precision.
//!
//! The torus ([`torus`]) wraps bodies across its edges and resolves contacts across the seam with image
//! colliders attached to the bodies themselves, so the seam has the same physics as the interior.
//!
//! Contacts are reported geometrically after each step: two robots touch when their centre distance
//! (minimum image on the torus) is at most `r_i + r_j + 1 mm`, a robot touches a wall when it is within
//! its radius + 1 mm of it (an open arena has none). Rapier's contact pairs are not used for this: they include speculative ones
//! across gaps.

pub mod torus;

use crate::error::{Error, Result};
use crate::robot::{Drive, Robot};
use crate::world::{Arena, Physics, Spawn, World};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rapier2d::prelude::*;

/// Tolerance of the geometric contact test, in m.
pub const CONTACT_TOLERANCE: f64 = 1e-3;

/// Collision group of the robots' own colliders.
pub(crate) const G_ROBOT: Group = Group::GROUP_1;
/// Collision group of the torus image colliders.
pub(crate) const G_IMAGE: Group = Group::GROUP_2;
/// Collision group of the walls.
pub(crate) const G_WALL: Group = Group::GROUP_3;
/// Collision group of ghost probes (sensors that interact with nothing).
pub(crate) const G_GHOST: Group = Group::GROUP_4;

/// What the simulation knows about one agent besides its state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AgentInfo {
    /// Index of its team in the world's team list.
    pub team: usize,
    /// Index of its population in the world file.
    pub population: usize,
    /// Its physical values.
    pub robot: Robot,
}

/// The state of every agent: enough to restart a simulation exactly where it was.
#[derive(Debug, Clone, PartialEq)]
pub struct SimState {
    /// Steps taken so far.
    pub step: u64,
    /// Positions in m.
    pub positions: Vec<[f64; 2]>,
    /// Velocities in m/s.
    pub velocities: Vec<[f64; 2]>,
    /// Headings in rad, in (-pi, pi].
    pub headings: Vec<f64>,
}

/// Contacts found after one step.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Contacts {
    /// Pairs of touching robots `(i, j)`, `i < j`, in increasing order.
    pub pairs: Vec<(u32, u32)>,
    /// Robots touching a wall, in increasing order.
    pub walls: Vec<u32>,
    /// Largest overlap this step, as a fraction of the smaller radius (0 when nothing overlaps).
    pub worst_overlap: f64,
}

/// A running simulation.
pub struct Sim {
    pw: PhysicsWorld,
    arena: Arena,
    physics: Physics,
    agents: Vec<AgentInfo>,
    bodies: Vec<RigidBodyHandle>,
    seam: Option<torus::Seam>,
    state: SimState,
    contacts: Contacts,
    seam_crossings: u64,
    max_radius: f64,
}

impl Sim {
    /// A new simulation of `world`, its robots placed by `seed` (spawn regions, no overlaps).
    pub fn new(world: &World, seed: u64) -> Result<Sim> {
        let state = spawn(world, seed)?;
        Self::from_state(world, state)
    }

    /// A simulation of `world` starting from `state` (e.g. a snapshot of another run).
    pub fn from_state(world: &World, state: SimState) -> Result<Sim> {
        let RapierScene {
            pw,
            agents,
            bodies,
            seam,
        } = RapierScene::build(world, &state)?;
        let max_radius = agents.iter().map(|a| a.robot.radius).fold(0.0, f64::max);
        let mut sim = Sim {
            pw,
            arena: world.arena(),
            physics: world.spec.physics.clone(),
            agents,
            bodies,
            seam,
            state,
            contacts: Contacts::default(),
            seam_crossings: 0,
            max_radius,
        };
        sim.contacts = sim.find_contacts();
        Ok(sim)
    }

    /// Advance one time step with one command per agent, in its drive's channels (`[f_x, f_y]` for
    /// holonomic robots, `[a_R, a_F]` for unicycles, `[a_v, a_omega]` for `unicycle_velocity`,
    /// `[a_x, a_y, a_omega]` for `holonomic_velocity`), each in [-1, 1]: values outside are clipped,
    /// non-finite ones refused, a channel the command lacks is 0.
    pub fn step<A: AsRef<[f64]>>(&mut self, actions: &[A]) -> Result<&Contacts> {
        let n = self.agents.len();
        if actions.len() != n {
            return Err(Error::Invalid(format!(
                "{} actions for {n} robots",
                actions.len()
            )));
        }
        if let Some(i) = actions
            .iter()
            .position(|a| !a.as_ref().iter().all(|x| x.is_finite()))
        {
            return Err(Error::Invalid(format!(
                "action of robot {i} is not finite: {:?}",
                actions[i].as_ref()
            )));
        }
        let substeps = self.physics.substeps;
        let h = self.physics.dt / substeps as f64;
        for _ in 0..substeps {
            for (i, a) in actions.iter().enumerate() {
                let a = a.as_ref();
                let ch = |c: usize| a.get(c).map_or(0.0, |x| x.clamp(-1.0, 1.0));
                let r = &self.agents[i].robot;
                let v = self.state.velocities[i];
                let nv = match r.drive {
                    Drive::Holonomic => {
                        let f = [r.max_force * ch(0), r.max_force * ch(1)];
                        [
                            r.next_velocity(v[0], f[0], h),
                            r.next_velocity(v[1], f[1], h),
                        ]
                    }
                    Drive::Unicycle => {
                        let th = wrap_angle(self.state.headings[i] + r.max_turn_rate * ch(0) * h);
                        self.state.headings[i] = th;
                        let thrust = r.max_force * (ch(1) + 1.0) * 0.5;
                        let f = [thrust * th.cos(), thrust * th.sin()];
                        [
                            r.next_velocity(v[0], f[0], h),
                            r.next_velocity(v[1], f[1], h),
                        ]
                    }
                    Drive::UnicycleVelocity => {
                        let th = self.state.headings[i];
                        let speed = r.max_speed * ch(0);
                        self.state.headings[i] = wrap_angle(th + r.max_turn_rate * ch(1) * h);
                        [speed * th.cos(), speed * th.sin()]
                    }
                    Drive::HolonomicVelocity => {
                        let th = self.state.headings[i];
                        self.state.headings[i] = wrap_angle(th + r.max_turn_rate * ch(2) * h);
                        [r.max_speed * ch(0), r.max_speed * ch(1)]
                    }
                };
                self.pw.bodies[self.bodies[i]]
                    .set_linvel(Vector::new(nv[0] as Real, nv[1] as Real), true);
            }
            self.pw.step();
            self.read_back();
        }
        self.state.step += 1;
        self.contacts = self.find_contacts();
        Ok(&self.contacts)
    }

    /// Read positions and velocities back from Rapier: clip speeds, wrap the torus, update the seam.
    fn read_back(&mut self) {
        let hw = self.arena.half_width();
        for i in 0..self.agents.len() {
            let s = self.agents[i].robot.max_speed as Real;
            let body = &mut self.pw.bodies[self.bodies[i]];
            let v = body.linvel();
            let cv = Vector::new(v.x.clamp(-s, s), v.y.clamp(-s, s));
            if cv != v {
                body.set_linvel(cv, false);
            }
            let mut t = body.translation();
            if let Arena::Torus { size } = self.arena {
                let (l, h) = (size as Real, hw as Real);
                let mut moved = false;
                for c in [&mut t.x, &mut t.y] {
                    if *c >= h {
                        *c -= l;
                        moved = true;
                    } else if *c < -h {
                        *c += l;
                        moved = true;
                    }
                }
                if moved {
                    body.set_translation(t, false);
                    self.seam_crossings += 1;
                }
            }
            self.state.positions[i] = [t.x as f64, t.y as f64];
            self.state.velocities[i] = [cv.x as f64, cv.y as f64];
        }
        if let Some(seam) = &mut self.seam {
            seam.update(&mut self.pw, &self.state.positions);
        }
    }

    /// Touching pairs and wall contacts by geometric distance.
    fn find_contacts(&self) -> Contacts {
        let n = self.agents.len();
        let mut c = Contacts::default();
        let reach = 2.0 * self.max_radius + CONTACT_TOLERANCE;
        let pos = &self.state.positions;
        for i in 0..n {
            let ri = self.agents[i].robot.radius;
            for j in i + 1..n {
                let d = self.arena.delta(pos[i], pos[j]);
                if d[0].abs() > reach || d[1].abs() > reach {
                    continue;
                }
                let rj = self.agents[j].robot.radius;
                let dist = (d[0] * d[0] + d[1] * d[1]).sqrt();
                if dist <= ri + rj + CONTACT_TOLERANCE {
                    c.pairs.push((i as u32, j as u32));
                    c.worst_overlap = c.worst_overlap.max((ri + rj - dist) / ri.min(rj));
                }
            }
            if let Arena::Walled { half_width } = self.arena {
                let gap = half_width - pos[i][0].abs().max(pos[i][1].abs());
                if gap <= ri + CONTACT_TOLERANCE {
                    c.walls.push(i as u32);
                    c.worst_overlap = c.worst_overlap.max((ri - gap) / ri);
                }
            }
        }
        c
    }

    /// The arena.
    pub fn arena(&self) -> Arena {
        self.arena
    }
    /// The physics parameters.
    pub fn physics(&self) -> &Physics {
        &self.physics
    }
    /// Every agent's team, population and robot values.
    pub fn agents(&self) -> &[AgentInfo] {
        &self.agents
    }
    /// Number of agents.
    pub fn len(&self) -> usize {
        self.agents.len()
    }
    /// Whether the world has no agents.
    pub fn is_empty(&self) -> bool {
        self.agents.is_empty()
    }
    /// The current state (positions, velocities, headings, step).
    pub fn state(&self) -> &SimState {
        &self.state
    }
    /// Positions in m.
    pub fn positions(&self) -> &[[f64; 2]] {
        &self.state.positions
    }
    /// Velocities in m/s.
    pub fn velocities(&self) -> &[[f64; 2]] {
        &self.state.velocities
    }
    /// Headings in rad.
    pub fn headings(&self) -> &[f64] {
        &self.state.headings
    }
    /// Steps taken.
    pub fn step_count(&self) -> u64 {
        self.state.step
    }
    /// Contacts after the last step (or at the start).
    pub fn contacts(&self) -> &Contacts {
        &self.contacts
    }
    /// How many times a body crossed the torus seam so far.
    pub fn seam_crossings(&self) -> u64 {
        self.seam_crossings
    }
    /// Insert a ghost: a sensor ball on a kinematic body at `pos`, in a collision group that interacts with
    /// nothing, so it never touches a robot or a wall and never generates a contact or intersection event.
    /// Ghosts are not agents: no observation ever sees them. Use them on a clone of a snapshot (a simulation
    /// rebuilt with [`Sim::from_state`]), never on a live run.
    pub fn insert_ghost(&mut self, pos: [f64; 2], radius: f64) -> ColliderHandle {
        let body = self.pw.insert_body(
            RigidBodyBuilder::kinematic_position_based()
                .translation(Vector::new(pos[0] as Real, pos[1] as Real)),
        );
        let c = ColliderBuilder::ball(radius as Real)
            .sensor(true)
            .density(0.0)
            .collision_groups(InteractionGroups::new(
                G_GHOST,
                Group::NONE,
                InteractionTestMode::And,
            ))
            .user_data(u128::MAX - 1);
        let h = self.pw.insert_collider(c, Some(body));
        // bring the broad phase up to date so that shape queries see every collider
        self.pw.detect_collisions(&(), &());
        h
    }

    /// The real robots a disc of `radius` at `pos` would overlap: a shape query at that pose against the
    /// broad phase as of the last step or [`Sim::insert_ghost`] (no update per query; ghosts and torus
    /// images excluded).
    pub fn overlapping(&self, pos: [f64; 2], radius: f64) -> Vec<usize> {
        let shape = rapier2d::parry::shape::Ball::new(radius as Real);
        let pose = Pose::from_translation(Vector::new(pos[0] as Real, pos[1] as Real));
        let filter = QueryFilter::default()
            .exclude_sensors()
            .groups(InteractionGroups::new(
                G_ROBOT,
                G_ROBOT | G_IMAGE,
                InteractionTestMode::And,
            ));
        let mut out: Vec<usize> = self
            .pw
            .intersect_shape(pose, &shape, filter)
            .map(|(_, c)| c.user_data as usize)
            .collect();
        out.sort_unstable();
        out
    }

    /// The underlying Rapier world (read-only), e.g. for queries.
    pub fn physics_world(&self) -> &PhysicsWorld {
        &self.pw
    }
}

/// The Rapier objects of a simulation as [`Sim::new`] builds them, and nothing else: the world with its
/// integration parameters, one dynamic disc per robot (radius, mass, friction, restitution, rotations
/// locked, never asleep), the walls of a walled arena and, on a torus, the seam's image colliders,
/// enabled for the starting positions. [`Sim`] steps one of these with its drives, read-back and
/// contacts around it; `bench --what rapier` steps one bare.
pub struct RapierScene {
    /// The Rapier world.
    pub pw: PhysicsWorld,
    /// Every agent's team, population and robot values, in body order.
    pub agents: Vec<AgentInfo>,
    /// One body per agent.
    pub bodies: Vec<RigidBodyHandle>,
    seam: Option<torus::Seam>,
}

impl RapierScene {
    /// The Rapier objects of `world` with its robots at `state`; an error when `state` does not hold one
    /// finite entry per robot.
    pub fn build(world: &World, state: &SimState) -> Result<RapierScene> {
        let mut agents = Vec::new();
        for (pi, p) in world.populations.iter().enumerate() {
            for _ in 0..p.spec.count {
                agents.push(AgentInfo {
                    team: p.team,
                    population: pi,
                    robot: p.robot,
                });
            }
        }
        let n = agents.len();
        if state.positions.len() != n || state.velocities.len() != n || state.headings.len() != n {
            return Err(Error::Invalid(format!(
                "state has {} positions, {} velocities, {} headings for a world of {n} robots",
                state.positions.len(),
                state.velocities.len(),
                state.headings.len()
            )));
        }
        let ph = &world.spec.physics;
        let mut pw = PhysicsWorld::new();
        pw.gravity = Vector::ZERO;
        let ip = &mut pw.integration_parameters;
        ip.dt = (ph.dt / ph.substeps as f64) as Real;
        ip.normalized_prediction_distance = ph.prediction_distance as Real;
        ip.num_solver_iterations = ph.solver_iterations;
        ip.contact_softness = SpringCoefficients::new(
            ph.contact_natural_frequency as Real,
            ph.contact_damping_ratio as Real,
        );
        ip.static_contact_softness = SpringCoefficients::new(
            ph.wall_natural_frequency as Real,
            ph.wall_damping_ratio as Real,
        );
        ip.normalized_max_corrective_velocity = ph.max_corrective_velocity as Real;

        let arena = world.arena();
        let max_radius = agents.iter().map(|a| a.robot.radius).fold(0.0, f64::max);
        if let Arena::Walled { half_width } = arena {
            add_walls(&mut pw, half_width, ph);
        }
        let mut bodies = Vec::with_capacity(n);
        for (i, a) in agents.iter().enumerate() {
            let p = state.positions[i];
            let v = state.velocities[i];
            if !(p.iter().chain(v.iter()).all(|x| x.is_finite()) && state.headings[i].is_finite()) {
                return Err(Error::Invalid(format!("state of robot {i} is not finite")));
            }
            let body = RigidBodyBuilder::dynamic()
                .translation(Vector::new(p[0] as Real, p[1] as Real))
                .linvel(Vector::new(v[0] as Real, v[1] as Real))
                .lock_rotations()
                .can_sleep(false)
                .user_data(i as u128);
            let h = pw.insert_body(body);
            let col = ColliderBuilder::ball(a.robot.radius as Real)
                .mass(a.robot.mass as Real)
                .friction(ph.friction as Real)
                .restitution(ph.restitution as Real)
                .collision_groups(InteractionGroups::new(
                    G_ROBOT,
                    G_ROBOT | G_IMAGE | G_WALL,
                    InteractionTestMode::And,
                ))
                .user_data(i as u128);
            pw.insert_collider(col, Some(h));
            bodies.push(h);
        }
        let seam = match arena {
            Arena::Torus { size } => {
                let max_speed = agents.iter().map(|a| a.robot.max_speed).fold(0.0, f64::max);
                let margin =
                    2.0 * max_radius + ph.prediction_distance + 4.0 * max_speed * ph.dt + 0.01;
                let mut seam = torus::Seam::new(&mut pw, &bodies, &agents, size, margin, ph);
                seam.update(&mut pw, &state.positions);
                Some(seam)
            }
            Arena::Walled { .. } | Arena::Open { .. } => None,
        };
        Ok(RapierScene {
            pw,
            agents,
            bodies,
            seam,
        })
    }
}

/// Wrap an angle into (-pi, pi].
#[inline]
pub fn wrap_angle(a: f64) -> f64 {
    use std::f64::consts::PI;
    let w = (a + PI).rem_euclid(2.0 * PI) - PI;
    if w <= -PI {
        w + 2.0 * PI
    } else {
        w
    }
}

/// Uniform random actions in [-1, 1] for every agent (the `random` controller).
pub fn random_actions(rng: &mut impl Rng, out: &mut [[f64; 2]]) {
    for a in out {
        *a = [rng.random_range(-1.0..=1.0), rng.random_range(-1.0..=1.0)];
    }
}

fn add_walls(pw: &mut PhysicsWorld, half_width: f64, ph: &Physics) {
    let t = 0.5_f64.max(half_width * 0.5);
    let hw = half_width;
    let body = pw.insert_body(RigidBodyBuilder::fixed());
    let groups = InteractionGroups::new(G_WALL, G_ROBOT, InteractionTestMode::And);
    for (cx, cy, hx, hy) in [
        (-hw - t, 0.0, t, hw + 2.0 * t),
        (hw + t, 0.0, t, hw + 2.0 * t),
        (0.0, -hw - t, hw + 2.0 * t, t),
        (0.0, hw + t, hw + 2.0 * t, t),
    ] {
        let c = ColliderBuilder::cuboid(hx as Real, hy as Real)
            .translation(Vector::new(cx as Real, cy as Real))
            .friction(ph.friction as Real)
            .restitution(ph.restitution as Real)
            .collision_groups(groups)
            .user_data(u128::MAX);
        pw.insert_collider(c, Some(body));
    }
}

/// Place every population's robots without overlaps, from `seed`.
pub fn spawn(world: &World, seed: u64) -> Result<SimState> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let arena = world.arena();
    let he = arena.half_extents();
    let mut positions: Vec<[f64; 2]> = Vec::new();
    let mut radii: Vec<f64> = Vec::new();
    let mut headings = Vec::new();
    const GAP: f64 = 0.005;
    for (pi, p) in world.populations.iter().enumerate() {
        let r = p.robot.radius;
        let gap = p.spec.spacing.unwrap_or(GAP);
        // per axis: the square arenas have one half width, an open rectangle two
        let lim = he.map(|h| if arena.is_torus() { h } else { h - r - GAP });
        if lim[0] <= 0.0 || lim[1] <= 0.0 {
            return Err(Error::input(
                &world.file,
                format!("population {pi} ({})", p.spec.name),
                "radius",
                "robot does not fit in the arena",
            ));
        }
        for k in 0..p.spec.count {
            let mut placed = None;
            for _ in 0..20_000 {
                let q = match &p.spec.spawn {
                    None => [
                        rng.random_range(-lim[0]..lim[0]),
                        rng.random_range(-lim[1]..lim[1]),
                    ],
                    Some(Spawn::Uniform { min, max }) => {
                        let lo = [min[0].max(-lim[0]), min[1].max(-lim[1])];
                        let hi = [max[0].min(lim[0]), max[1].min(lim[1])];
                        [
                            sample(&mut rng, lo[0], hi[0]),
                            sample(&mut rng, lo[1], hi[1]),
                        ]
                    }
                    Some(Spawn::Cluster { center, sigma }) => {
                        let g: [f64; 2] = [
                            rng.sample(rand_distr::StandardNormal),
                            rng.sample(rand_distr::StandardNormal),
                        ];
                        [
                            (center[0] + sigma * g[0]).clamp(-lim[0], lim[0]),
                            (center[1] + sigma * g[1]).clamp(-lim[1], lim[1]),
                        ]
                    }
                };
                let q = arena.wrap(q);
                if positions
                    .iter()
                    .zip(&radii)
                    .all(|(o, ro)| arena.distance(*o, q) > r + ro + gap)
                {
                    placed = Some(q);
                    break;
                }
            }
            let q = placed.ok_or_else(|| {
                Error::input(
                    &world.file,
                    format!("population {pi} ({})", p.spec.name),
                    "spawn",
                    format!("could not place robot {k} of {} without overlap: the spawn region is too crowded", p.spec.count),
                )
            })?;
            positions.push(q);
            radii.push(r);
            headings.push(match p.spec.heading {
                Some(h) => wrap_angle(h),
                None => wrap_angle(rng.random_range(-std::f64::consts::PI..std::f64::consts::PI)),
            });
        }
    }
    let n = positions.len();
    Ok(SimState {
        step: 0,
        positions,
        velocities: vec![[0.0; 2]; n],
        headings,
    })
}

fn sample(rng: &mut impl Rng, lo: f64, hi: f64) -> f64 {
    if hi > lo {
        rng.random_range(lo..hi)
    } else {
        lo
    }
}
