//! Embeds the ReMemNav agent with an environment and a reasoner of its own, and no HTTP stack.
//!
//! ```text
//! cargo run -p rememnav-agent --no-default-features --example embed_agent
//! ```
//!
//! Two traits are all an embedder implements (`crates/agent/README.md` walks through them):
//!
//! * [`Environment`] (from `rememnav-geometry`): here [`GridWorld`], three rooms on a 2-D
//!   occupancy grid with a potted plant in one of them. It renders the six RGB-D views the agent
//!   needs (depth for the navigability mask and the free rays, colour for the images a VLM would
//!   see) with a small ray caster, and moves a round body with collisions.
//! * [`Reasoner`]: here [`FloorPlanReasoner`], a scripted stand-in for the VLM that reads the
//!   floor plan instead of the images. It is a real policy, deterministic, and it answers the
//!   four queries from geometry: navigate towards the plant when it is in line of sight of a
//!   view, else along the shortest path; verify only when close; pick the arrow that ends
//!   nearest the plant, or whose end is geodesically closest to it while exploring.
//!
//! The loop ([`run_episode`]) is the crate's; it prints one line per decision step and exits
//! with an error when the agent does not stop next to the plant.

#![allow(clippy::print_stdout, reason = "an example prints what it does")]

use std::f64::consts::{PI, SQRT_2};
use std::future::{Future, ready};
use std::process::ExitCode;
use std::sync::Arc;
use std::task::{Context, Poll, Wake};

use rememnav_agent::{
    ActionMode, Agent, AgentConfig, BackendInfo, BackendResult, BoxFuture, CorrectAnswer,
    CorrectRequest, EpisodeEnd, ModuleSwitches, NavigateAnswer, NavigateRequest, Reasoner,
    SelectActionAnswer, SelectActionRequest, StepRecord, VerifyAnswer, VerifyRequest, run_episode,
};
use rememnav_geometry::{
    Action, AgentPose, Camera, CameraIntrinsics, CameraMount, DepthImage, Environment,
    MotionSummary, Observation, Point3, Real, RgbImage, StepResult, Vec3, ViewLabel,
    ViewObservation, endpoint_in_world, wrap_angle,
};

/// The floor plan, north up: `#` wall, `P` the plant, letters the rooms' floor (b bedroom,
/// h hall, l living room, `:` a doorway). Each character is a 0.5 m square.
const PLAN: [&str; 13] = [
    "####################",
    "#hhhhhhh#llllllllll#",
    "#hhhhhhh#llllllllll#",
    "#hhhhhhh:llllllllll#",
    "#hhhhhhh:llllllllll#",
    "#hhhhhhh#lllllllPll#",
    "#hhhhhhh#llllllllll#",
    "###::####llllllllll#",
    "#bbbbbbb#llllllllll#",
    "#bbbbbbb#llllllllll#",
    "#bbbbbbb#llllllllll#",
    "#bbbbbbb#llllllllll#",
    "####################",
];
const CELL_M: Real = 0.5;
const WALL_HEIGHT_M: Real = 2.5;
const PLANT_HEIGHT_M: Real = 0.9;
const BODY_RADIUS_M: Real = 0.18;
const MAX_DEPTH_M: Real = 10.0;
/// The episode succeeds when the agent stops within this distance of the plant (as ObjectNav).
const SUCCESS_M: Real = 1.0;
/// The scripted reasoner notices the plant up to this far, and confirms it only this close.
const SEE_M: Real = 6.0;
const VERIFY_M: Real = 3.0;
/// An approach arrow reaches the plant when it ends this close to it.
const REACH_M: Real = 1.0;

/// The grid shared by the environment (which renders and collides with it) and the reasoner
/// (which plans on it). Cell `(x, y)` covers `[x, x + 1) × [y, y + 1)` cells from the south-west
/// corner, so that world +X is east and +Y north.
struct FloorPlan {
    cells: Vec<Vec<u8>>,
    plant: (usize, usize),
    /// Geodesic distance (metres, 8-connected) from each cell to the plant's cell.
    to_plant: Vec<Vec<Real>>,
}

impl FloorPlan {
    fn new() -> Self {
        let cells: Vec<Vec<u8>> = PLAN.iter().rev().map(|row| row.bytes().collect()).collect();
        let plant = (0..cells.len())
            .flat_map(|y| (0..cells[y].len()).map(move |x| (x, y)))
            .find(|&(x, y)| cells[y][x] == b'P')
            .expect("the plan has a plant");
        let mut plan = Self { to_plant: Vec::new(), cells, plant };
        plan.to_plant = plan.distances_to_plant();
        plan
    }

    /// The cell at `(x, y)` metres; `#` outside the plan.
    fn at(&self, x: Real, y: Real) -> u8 {
        let (cx, cy) = ((x / CELL_M).floor(), (y / CELL_M).floor());
        let row = if cy >= 0.0 { self.cells.get(cy as usize) } else { None };
        row.and_then(|r| if cx >= 0.0 { r.get(cx as usize) } else { None }).copied().unwrap_or(b'#')
    }

    /// How tall what stands in a cell is (0: floor).
    fn height(cell: u8) -> Real {
        match cell {
            b'#' => WALL_HEIGHT_M,
            b'P' => PLANT_HEIGHT_M,
            _ => 0.0,
        }
    }

    /// A small Dijkstra over free cells (diagonals only where both sides are free).
    fn distances_to_plant(&self) -> Vec<Vec<Real>> {
        let (w, h) = (self.cells[0].len(), self.cells.len());
        let mut dist = vec![vec![Real::INFINITY; w]; h];
        let mut queue: Vec<((usize, usize), Real)> = vec![(self.plant, 0.0)];
        dist[self.plant.1][self.plant.0] = 0.0;
        while let Some(i) = (0..queue.len()).min_by(|&a, &b| queue[a].1.total_cmp(&queue[b].1)) {
            let ((x, y), d) = queue.swap_remove(i);
            for (dx, dy) in [(-1, 0), (1, 0), (0, -1), (0, 1), (-1, -1), (-1, 1), (1, -1), (1, 1)] {
                let (nx, ny) = (x.wrapping_add_signed(dx), y.wrapping_add_signed(dy));
                let free = |x: usize, y: usize| Self::height(self.cells[y][x]) == 0.0;
                if nx >= w || ny >= h || !free(nx, ny) || !free(nx, y) || !free(x, ny) {
                    continue;
                }
                let nd = d + CELL_M * if dx != 0 && dy != 0 { SQRT_2 } else { 1.0 };
                if nd < dist[ny][nx] {
                    dist[ny][nx] = nd;
                    queue.push(((nx, ny), nd));
                }
            }
        }
        dist
    }

    fn plant_centre(&self) -> Point3 {
        let (x, y) = self.plant;
        Point3::new((x as Real + 0.5) * CELL_M, (y as Real + 0.5) * CELL_M, 0.0)
    }

    /// Planar distance from `p` to the plant's footprint.
    fn distance_to_plant(&self, p: &Point3) -> Real {
        let c = self.plant_centre();
        let d = |v: Real| (v.abs() - CELL_M / 2.0).max(0.0);
        d(p.x - c.x).hypot(d(p.y - c.y))
    }

    /// Geodesic distance from `p` to the plant (infinite inside a wall).
    fn geodesic_to_plant(&self, p: &Point3) -> Real {
        let (x, y) = ((p.x / CELL_M).floor(), (p.y / CELL_M).floor());
        if x < 0.0 || y < 0.0 {
            return Real::INFINITY;
        }
        let row = self.to_plant.get(y as usize);
        row.and_then(|r| r.get(x as usize)).copied().unwrap_or(Real::INFINITY)
    }

    /// Whether the segment `a`–`b` crosses no wall (the plant does not block the view of itself).
    fn line_of_sight(&self, a: &Point3, b: &Point3) -> bool {
        let n = ((b - a).xy().norm() / 0.05).ceil().max(1.0) as usize;
        (0..=n).all(|i| {
            let p = a + (b - a) * (i as Real / n as Real);
            self.at(p.x, p.y) != b'#'
        })
    }

    /// Whether a body of [`BODY_RADIUS_M`] at `p` touches nothing.
    fn body_fits(&self, p: &Point3) -> bool {
        let r = BODY_RADIUS_M;
        let cells = |v: Real| ((v - r) / CELL_M).floor() as i64..=((v + r) / CELL_M).floor() as i64;
        cells(p.x).all(|cx| {
            cells(p.y).all(|cy| {
                let (x0, y0) = (cx as Real * CELL_M, cy as Real * CELL_M);
                let free = Self::height(self.at(x0 + 0.01, y0 + 0.01)) == 0.0;
                let (nx, ny) = (p.x.clamp(x0, x0 + CELL_M), p.y.clamp(y0, y0 + CELL_M));
                free || (p.x - nx).hypot(p.y - ny) >= r
            })
        })
    }

    /// Casts one camera ray (`ray` has unit z-depth, so the hit's `t` is its depth): the first
    /// of floor, ceiling, wall or plant, by a grid walk (Amanatides–Woo) in the plane.
    fn cast(&self, from: &Point3, ray: &Vec3) -> Option<(Real, [u8; 3])> {
        let floor = if ray.z < 0.0 { -from.z / ray.z } else { Real::INFINITY };
        let ceiling = if ray.z > 0.0 { (WALL_HEIGHT_M - from.z) / ray.z } else { Real::INFINITY };
        let limit = floor.min(ceiling).min(MAX_DEPTH_M);
        let (mut cx, mut cy) = ((from.x / CELL_M).floor(), (from.y / CELL_M).floor());
        let step = |d: Real| if d > 0.0 { 1.0 } else { -1.0 };
        let next = |c: Real, p: Real, d: Real| {
            let boundary = if d > 0.0 { c + 1.0 } else { c };
            if d == 0.0 { Real::INFINITY } else { (boundary * CELL_M - p) / d }
        };
        let (mut tx, mut ty) = (next(cx, from.x, ray.x), next(cy, from.y, ray.y));
        let (dtx, dty) = ((CELL_M / ray.x).abs(), (CELL_M / ray.y).abs());
        let (mut entry, mut east_west) = (0.0, false);
        while entry < limit {
            let exit = tx.min(ty);
            let cell = self.at((cx + 0.5) * CELL_M, (cy + 0.5) * CELL_M);
            let height = Self::height(cell);
            let z_entry = from.z + entry * ray.z;
            let shade = |rgb: [u8; 3], k: u8| rgb.map(|c| c - c / k);
            let colour = if cell == b'P' { [40, 150, 60] } else { [210, 190, 160] };
            if height > 0.0 && z_entry <= height {
                return Some((entry, shade(colour, if east_west { 5 } else { 3 })));
            }
            let top = (height - from.z) / ray.z;
            if height > 0.0 && ray.z < 0.0 && (entry..=exit).contains(&top) {
                return Some((top, colour));
            }
            (entry, east_west) = (exit, tx < ty);
            if tx < ty {
                (cx, tx) = (cx + step(ray.x), tx + dtx);
            } else {
                (cy, ty) = (cy + step(ray.y), ty + dty);
            }
        }
        if floor <= ceiling && floor <= MAX_DEPTH_M {
            Some((floor, [120, 110, 100]))
        } else {
            (ceiling <= MAX_DEPTH_M).then_some((ceiling, [240, 240, 240]))
        }
    }
}

/// Our own [`Environment`]: a round body on the floor plan, seen through six pinhole cameras.
struct GridWorld {
    plan: Arc<FloorPlan>,
    intrinsics: CameraIntrinsics,
    mount: CameraMount,
    start: AgentPose,
    pose: AgentPose,
    step: u32,
    max_steps: u32,
}

/// Why the world refused a call.
#[derive(Debug)]
struct WorldError(String);

impl std::fmt::Display for WorldError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for WorldError {}

impl GridWorld {
    /// Renders the view `view` at the current pose: colour and z-depth (0: nothing in range).
    fn render(&self, view: ViewLabel) -> Result<ViewObservation, WorldError> {
        let k = self.intrinsics;
        let camera = Camera::for_view(k, &self.pose, &self.mount, view);
        let (centre, rotation) = (camera.center_in_world(), camera.world_from_camera().rotation);
        let (mut rgb, mut depth) = (Vec::new(), Vec::new());
        for row in 0..k.height() {
            for col in 0..k.width() {
                let u = (Real::from(col) + 0.5 - k.cx()) / k.fx();
                let v = (Real::from(row) + 0.5 - k.cy()) / k.fy();
                let hit = self.plan.cast(&centre, &(rotation * Vec3::new(u, v, 1.0)));
                let (d, colour) = hit.unwrap_or((0.0, [0, 0, 0]));
                depth.push(d as f32);
                rgb.push(colour);
            }
        }
        let bad = |e: rememnav_geometry::GeometryError| WorldError(e.to_string());
        Ok(ViewObservation {
            view,
            rgb: RgbImage::from_vec(k.width(), k.height(), rgb).map_err(bad)?.into(),
            depth: DepthImage::from_vec(k.width(), k.height(), depth).map_err(bad)?,
        })
    }

    fn observe(&self) -> Result<Observation, WorldError> {
        let [a, b, c, d, e, f] = ViewLabel::ALL.map(|view| self.render(view));
        Ok(Observation {
            step: self.step,
            pose: self.pose,
            pose_source: rememnav_geometry::PoseSource::GroundTruth,
            intrinsics: self.intrinsics,
            mount: self.mount,
            views: [a?, b?, c?, d?, e?, f?],
            privileged: None, // only the oracle backends read ground truth; ours does not
        })
    }
}

impl Environment for GridWorld {
    type Error = WorldError;

    fn reset(&mut self) -> Result<Observation, WorldError> {
        (self.pose, self.step) = (self.start, 0);
        self.observe()
    }

    /// Turns, then walks forward in 5 cm sub-steps, sliding along walls, until the move is done
    /// or the body is stuck.
    fn step(&mut self, action: &Action) -> Result<StepResult, WorldError> {
        if self.step >= self.max_steps {
            return Err(WorldError(format!("the episode is over after {} steps", self.step)));
        }
        self.step += 1;
        let Action::Move(polar) = action else {
            let observation = self.observe()?;
            return Ok(StepResult { observation, done: true, motion: None });
        };
        let start = self.pose.position;
        let yaw = wrap_angle(self.pose.yaw_rad + polar.theta_rad);
        let (mut position, mut collisions) = (start, 0);
        let n = (polar.r_m / 0.05).ceil() as u32;
        for _ in 0..n {
            let d = Vec3::new(yaw.cos(), yaw.sin(), 0.0) * (polar.r_m / Real::from(n));
            let tries = [d, Vec3::new(d.x, 0.0, 0.0), Vec3::new(0.0, d.y, 0.0)];
            match tries.iter().position(|t| self.plan.body_fits(&(position + t))) {
                Some(i) => {
                    position += tries[i];
                    collisions += u32::from(i > 0);
                }
                None => {
                    collisions += 1;
                    break;
                }
            }
        }
        self.pose = AgentPose::new(position, yaw).map_err(|e| WorldError(e.to_string()))?;
        let motion = MotionSummary { displacement: position - start, collisions };
        let done = self.step >= self.max_steps;
        Ok(StepResult { observation: self.observe()?, done, motion: Some(motion) })
    }
}

/// Our own [`Reasoner`]: answers the four queries from the floor plan, as a VLM would from the
/// images (a VLM answers slowly and is sometimes wrong; this one is instant and deterministic).
struct FloorPlanReasoner {
    plan: Arc<FloorPlan>,
    hfov_rad: Real,
}

/// The view whose camera looks closest to the world bearing `bearing`, and how far off it looks.
fn view_facing(pose: &AgentPose, bearing: Real) -> (ViewLabel, Real) {
    let off = |v: ViewLabel| wrap_angle(bearing - v.camera_yaw(pose.yaw_rad)).abs();
    let best = ViewLabel::ALL.into_iter().min_by(|&a, &b| off(a).total_cmp(&off(b)));
    let view = best.unwrap_or(ViewLabel::Deg30);
    (view, off(view))
}

impl FloorPlanReasoner {
    /// The view in which the plant is in line of sight and within [`SEE_M`], if any.
    fn view_of_plant(&self, pose: &AgentPose) -> Option<ViewLabel> {
        let plant = self.plan.plant_centre();
        let (view, off) = view_facing(pose, pose.bearing_to(&plant));
        let seen = pose.planar_distance_to(&plant) <= SEE_M
            && self.plan.line_of_sight(&pose.position, &plant)
            && off < self.hfov_rad / 2.0;
        seen.then_some(view)
    }

    /// Where the shortest path to the plant leads: the view facing the farthest point of that
    /// path still in line of sight (the path walks down the geodesic distances cell by cell).
    fn view_along_path(&self, pose: &AgentPose) -> ViewLabel {
        let geodesic = |p: &Point3| self.plan.geodesic_to_plant(p);
        let (mut here, mut waypoint) = (pose.position, pose.position);
        loop {
            let neighbours = (-1..=1).flat_map(|dx| (-1..=1).map(move |dy| (dx, dy)));
            let next = neighbours
                .map(|(dx, dy)| here + Vec3::new(Real::from(dx), Real::from(dy), 0.0) * CELL_M)
                .min_by(|a, b| geodesic(a).total_cmp(&geodesic(b)))
                .unwrap_or(here);
            if geodesic(&next) >= geodesic(&here) {
                break;
            }
            here = next;
            if self.plan.line_of_sight(&pose.position, &here) {
                waypoint = here;
            }
        }
        view_facing(pose, pose.bearing_to(&waypoint)).0
    }

    fn room(&self, p: &Point3) -> &'static str {
        match self.plan.at(p.x, p.y) {
            b'b' => "the bedroom",
            b'h' => "the hall",
            b'l' => "the living room",
            _ => "a doorway",
        }
    }
}

impl Reasoner for FloorPlanReasoner {
    fn info(&self) -> BackendInfo {
        let settings = serde_json::json!({ "see_m": SEE_M, "verify_m": VERIFY_M });
        BackendInfo { kind: "scripted".into(), model: "floor-plan".into(), settings }
    }

    fn navigate<'a>(
        &'a self,
        r: &'a NavigateRequest<'a>,
    ) -> BoxFuture<'a, BackendResult<NavigateAnswer>> {
        let pose = r.observation.pose;
        let seen = self.view_of_plant(&pose);
        let direction = seen.unwrap_or_else(|| self.view_along_path(&pose));
        let rationale = match seen {
            Some(_) => format!("the {} is in this view", r.target),
            None => "the shortest way on the floor plan".to_owned(),
        };
        let description = format!("standing in {}", self.room(&pose.position));
        let answer = NavigateAnswer {
            direction,
            target_visible: seen.is_some(),
            rationale,
            description,
            raw: None,
            usage: None,
        };
        Box::pin(ready(Ok(answer)))
    }

    /// The trigger fired (a remembered place lies in the chosen direction); the floor plan's
    /// way is still the best one, so the direction is kept.
    fn correct<'a>(
        &'a self,
        r: &'a CorrectRequest<'a>,
    ) -> BoxFuture<'a, BackendResult<CorrectAnswer>> {
        let rationale =
            format!("been near here ({}), but the plan leads on", r.historical_description);
        let answer =
            CorrectAnswer { direction: r.initial_direction, rationale, raw: None, usage: None };
        Box::pin(ready(Ok(answer)))
    }

    fn verify<'a>(
        &'a self,
        r: &'a VerifyRequest<'a>,
    ) -> BoxFuture<'a, BackendResult<VerifyAnswer>> {
        let pose = &r.observation.pose;
        let close = self.plan.distance_to_plant(&pose.position) <= VERIFY_M;
        let verified = close && self.view_of_plant(pose) == Some(r.view);
        let rationale = if verified { "clearly a plant" } else { "too far to be sure" }.to_owned();
        Box::pin(ready(Ok(VerifyAnswer { verified, rationale, raw: None, usage: None })))
    }

    /// Approaching: the arrow that ends nearest the plant, 0 when none ends within [`REACH_M`].
    /// Exploring: the arrow whose end is geodesically closest to the plant.
    fn select_action<'a>(
        &'a self,
        r: &'a SelectActionRequest<'a>,
    ) -> BoxFuture<'a, BackendResult<SelectActionAnswer>> {
        let pose = &r.observation.pose;
        let cost = |c: &&rememnav_agent::sampling::Candidate| {
            let end = endpoint_in_world(pose, &c.action);
            match r.mode {
                ActionMode::Approach => self.plan.distance_to_plant(&end),
                ActionMode::Explore => self.plan.geodesic_to_plant(&end),
            }
        };
        let best = r.candidates.iter().min_by(|a, b| cost(a).total_cmp(&cost(b)));
        let number = match (best, r.mode) {
            (Some(c), ActionMode::Approach) if cost(&c) > REACH_M => 0,
            (Some(c), _) => c.number,
            (None, _) => 0,
        };
        let rationale = format!("arrow {number} of {}", r.candidates.len());
        Box::pin(ready(Ok(SelectActionAnswer { number, rationale, raw: None, usage: None })))
    }
}

/// Runs a future on this thread. The agent needs no particular runtime: any executor will do
/// (tokio's, `futures::executor::block_on`); this one parks the thread until woken.
fn block_on<F: Future>(future: F) -> F::Output {
    struct Unpark(std::thread::Thread);
    impl Wake for Unpark {
        fn wake(self: Arc<Self>) {
            self.0.unpark();
        }
    }
    let waker = Arc::new(Unpark(std::thread::current())).into();
    let mut cx = Context::from_waker(&waker);
    let mut future = std::pin::pin!(future);
    loop {
        if let Poll::Ready(output) = future.as_mut().poll(&mut cx) {
            return output;
        }
        std::thread::park();
    }
}

/// One line per decision: where the agent was, what it decided and how far the plant is.
fn print_step(plan: &FloorPlan, record: &StepRecord) {
    let (p, mut said) = (&record.pose, Vec::new());
    if let Some(answer) = record.navigate.as_ref().and_then(|q| q.answer.as_ref()) {
        let seen = if answer.target_visible { "plant seen" } else { answer.description.as_str() };
        said.push(format!("navigate {:3} ({seen})", answer.direction.degrees()));
    }
    if let Some(v) = record.verification.as_ref().and_then(|q| q.answer.as_ref()) {
        said.push(if v.verified { "verified" } else { "not verified" }.to_owned());
    }
    if let Some(c) = record.correction.as_ref().and_then(|q| q.answer.as_ref()) {
        said.push(format!("memory: corrected to {}", c.direction.degrees()));
    }
    said.push(match record.action {
        Action::Stop => "STOP: the goal estimate is within reach".to_owned(),
        Action::Move(m) => {
            let approach = record.mode == Some(ActionMode::Approach);
            let (mode, turn) = (if approach { "approach" } else { "explore" }, m.theta_rad);
            format!("{mode}: turn {:+4.0}° and go {:.2} m", turn.to_degrees(), m.r_m)
        }
    });
    let (x, y, yaw) = (p.position.x, p.position.y, p.yaw_rad.to_degrees());
    let plant = plan.distance_to_plant(&p.position);
    println!(
        "step {:2} ({x:5.2}, {y:5.2}) {yaw:4.0}°, plant {plant:4.2} m: {}",
        record.step,
        said.join(", ")
    );
    for fallback in &record.fallbacks {
        println!("        fallback: {fallback:?}");
    }
}

fn main() -> Result<ExitCode, Box<dyn std::error::Error>> {
    // The world and the reasoner share the floor plan: one renders it, the other plans on it.
    let plan = Arc::new(FloorPlan::new());
    let intrinsics = CameraIntrinsics::new(320, 240, 79f64.to_radians())?;
    let start = AgentPose::new(Point3::new(2.25, 1.25, 0.0), PI / 2.0)?; // in the bedroom, north
    let mount = CameraMount::default(); // 0.88 m high, looking 0.25 rad down
    let (pose, step, max_steps) = (start, 0, 50);
    let mut world =
        GridWorld { plan: Arc::clone(&plan), intrinsics, mount, start, pose, step, max_steps };
    let reasoner = FloorPlanReasoner { plan: Arc::clone(&plan), hfov_rad: intrinsics.hfov_rad() };

    // No tagger: semantic grounding (the "Angle α: tags" lines of the navigate query) is off.
    let modules = ModuleSwitches { semantic_grounding: false, ..ModuleSwitches::default() };
    let config = AgentConfig { modules, ..AgentConfig::default() };
    let mut agent = Agent::new(config, Arc::new(reasoner), None)?;

    // The seed feeds the backends' random draws (the oracle's noise); ours draws none.
    let on_step = |_: &Observation, record: &StepRecord| print_step(&plan, record);
    let run = block_on(run_episode(&mut agent, &mut world, "plant", 7, on_step))?;

    let distance = plan.distance_to_plant(&run.final_observation.pose.position);
    let success = run.end == EpisodeEnd::Stopped && distance <= SUCCESS_M;
    let steps = run.records.len();
    let outcome = if success { "success" } else { "failure" };
    println!("{outcome}: {:?} after {steps} steps, {distance:.2} m from the plant", run.end);
    Ok(if success { ExitCode::SUCCESS } else { ExitCode::FAILURE })
}
