//! Collision avoidance as a task of the hierarchy: one row per (link, obstacle) pair along
//! the separation normal, repulsive only, activated continuously.
//!
//! Row `i` is the distance `d_i` between link `b_i` and obstacle `o_i`, with the Jacobian of
//! a link point `p_i` projected on a normal `n_i` (obstacle → link) plus an angular term:
//! `J_i = n_iᵀ J_p(b_i, p_i) + c_iᵀ J_ω(b_i)` (1×n, the point Jacobian of our own model at
//! the point the engine's geometry gives). With `c_i = 0` and `p_i`, `n_i` the exact closest
//! point and normal this is the distance's gradient; [`sim::Proximity`](crate::sim::Proximity)
//! gives the gradient of a soft minimum of the distance instead, continuous where the
//! closest point jumps (`sim/soft_min.rs`). Drift `n_iᵀ J̇_p q̇ + c_iᵀ J̇_ω q̇` (the `ṅ` and
//! obstacle-acceleration terms are neglected, as in Flacco et al., ICRA 2012). Its command
//! is repulsive only (Khatib 1986):
//!
//! `a_i = k_P max(0, d_s − d_i) − k_D min(0, ḋ_i)`, `ḋ_i = J_i q̇ − n_iᵀ v_obs`,
//!
//! never negative: it pushes the link out when closer than the safety distance `d_s` and
//! brakes an approach, but never pulls the link towards an obstacle. The acceleration a row
//! asks for on top of the tasks above is `s_i = max(0, a_i − J̇_i q̇ − J_i Σ_{j<k} q̈_jc)`: if
//! the higher tasks already move the link away fast enough, the row asks for nothing.
//!
//! Continuity (Mansard, Khatib, Kheddar, IEEE T-RO 25(3), 2009): each row carries an
//! activation `h_i = h(d_i)`, 1 at or below `d_s`, 0 at or beyond the activation distance
//! `d_a`, the quintic smoothstep in between (C² in `d`). The task is resolved as the
//! activation-weighted damped least-squares problem
//!
//! `min ‖H (J̄ q̈ − s)‖² + λ² ‖q̈‖²`, `J̄ = J N_{k−1}`, `H = diag(h_i)`:
//!
//! `q̈_k = (J̄ᵀH²J̄ + λ²I)⁻¹ J̄ᵀH² s`, `N_k = N_{k−1} − (J̄ᵀH²J̄ + λ²I)⁻¹ J̄ᵀH²J̄`.
//!
//! Both are continuous in `h` and vanish as `h → 0` (an entering row changes neither the
//! torque nor the projector below it by a jump), where the undamped inverse of `H J̄` would
//! jump (`(hJ)† = J†/h`). `J̄ᵀ` lies in the range of `N_{k−1}`, so the tasks above are not
//! disturbed (the priority property). The cost is a fixed damping `λ` on the active rows:
//! at `h = 1` a row reaches `σ²/(σ² + λ²)` of its command (`σ` its projected Jacobian's
//! singular value). The n×n form above costs one n×n Cholesky factor whatever the number of
//! pairs.
//!
//! Self-collision (`self_collision = true` or `pairs`): a row per pair of links `(a, b)`,
//! after the obstacle rows, with the same command, activation and damping. Its distance is
//! the links' (`sim::SelfProximity`), its normal `n` points from `b` to `a`, and its
//! Jacobian is the difference of the two closest points' Jacobians,
//! `J_i = nᵀ J_p(a, p_a) + c_aᵀ J_ω(a) − nᵀ J_p(b, p_b) − c_bᵀ J_ω(b)` (the gradient of the
//! soft minimum over both links' points, `soft_min.rs`), its drift the same difference of
//! `J̇ q̇`, and `ḋ_i = J_i q̇` (both links move with `q`). Which pairs `self_collision = true`
//! takes: `self_pairs.rs`.

use nalgebra::{DMatrix, DVector, Vector3};

use super::kind::{Evaluation, Kind, Placement, Rows, Shape};
use super::self_pairs::self_collision_pairs;
use crate::control::config::{ImpedanceVariant, TaskKind};
use crate::control::error::task_label;
use crate::control::inverse::InverseKind;
use crate::control::reference::ReferenceShape;
use crate::control::ControlError;
use crate::dynamics::{point_bias_acceleration, point_jacobian, point_velocity, Data};
use crate::model::{LinkPoint, RobotModel};

/// Damping `λ` (m) of the avoidance rows when the configuration gives none.
pub const DEFAULT_AVOIDANCE_DAMPING: f64 = 0.05;

/// The geometry of one (link, obstacle) pair at the state of the step, as a distance query
/// gives it ([`sim::Proximity`](crate::sim::Proximity) computes it from the engine's
/// colliders).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairGeometry {
    /// Signed distance (m), < 0 when penetrating.
    pub distance: f64,
    /// The link's closest point (world, m).
    pub link_point: Vector3<f64>,
    /// Separation normal, from the obstacle towards the link (world; unit for the exact
    /// closest point, the weighted mean of unit normals, norm ≤ 1, for a soft minimum).
    pub normal: Vector3<f64>,
    /// Angular term `c` of the row, `J = nᵀ J_p(link_point) + cᵀ J_ω` (world, m): zero for
    /// the exact closest point ([`sim::DistanceGradient`](crate::sim::DistanceGradient)).
    pub couple: Vector3<f64>,
    /// Velocity of the obstacle's closest point (world, m/s); unused by a link–link pair
    /// (the other link's velocity is `J_p(b, p_b) q̇`).
    pub obstacle_velocity: Vector3<f64>,
    /// A link–link pair only: the other link's closest point `p_b` (world, m).
    pub other_point: Vector3<f64>,
    /// A link–link pair only: the other link's angular term `c_b` (world, m).
    pub other_couple: Vector3<f64>,
}

impl PairGeometry {
    /// A pair far away (inactive): what every row holds until its geometry is set.
    pub const FAR: Self = Self {
        distance: f64::INFINITY,
        link_point: Vector3::new(0.0, 0.0, 0.0),
        normal: Vector3::new(0.0, 0.0, 1.0),
        couple: Vector3::new(0.0, 0.0, 0.0),
        obstacle_velocity: Vector3::new(0.0, 0.0, 0.0),
        other_point: Vector3::new(0.0, 0.0, 0.0),
        other_couple: Vector3::new(0.0, 0.0, 0.0),
    };
}

/// A typed handle of one (link, obstacle) pair of an avoidance task, from
/// [`Controller::pair_ids`](crate::control::Controller::pair_ids) or
/// [`Controller::pair_id`](crate::control::Controller::pair_id), for
/// [`Controller::set_pair_geometry`](crate::control::Controller::set_pair_geometry).
///
/// ```
/// use nullspace::control::{Controller, ControllerConfig, TaskConfig, PairGeometry};
/// use nullspace::model::RobotModel;
///
/// let urdf = concat!(env!("CARGO_MANIFEST_DIR"), "/robots/lwr4.urdf");
/// let model = RobotModel::from_urdf_file(urdf, "tool")?;
/// let mut c = Controller::new(&model, ControllerConfig::pseudo_inverse(vec![
///     TaskConfig::position("tool").kp(100.0).kd(20.0),
///     TaskConfig::avoidance(&["forearm"], 0.15, 0.05, 100.0, 20.0).links(&["link_4"]),
/// ]))?;
/// let pair = c.pair_id(1, 4, 0).expect("link 4 (body 4) and the forearm");
/// c.set_pair_geometry(1, pair, PairGeometry::FAR)?;
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct PairId(pub(crate) usize);

/// An avoidance task resolved against the model: its pairs and gains.
#[derive(Clone, Debug)]
pub(crate) struct Avoidance {
    /// Body index of each link (in the order of the configuration).
    pub links: Vec<usize>,
    /// Obstacle names (in the order of the configuration).
    pub obstacles: Vec<String>,
    /// The link pairs `(a, b)` (body indices, `a < b`) of the self-collision rows, after
    /// the obstacle rows.
    pub self_pairs: Vec<(usize, usize)>,
    /// `d_a` (m): a pair is inactive at or beyond it.
    pub activation: f64,
    /// `d_s` (m): the distance the task keeps.
    pub safety: f64,
    /// `k_P` (1/s²) and `k_D` (1/s) of the repulsive command.
    pub kp: f64,
    pub kd: f64,
    /// `λ` (m) of the weighted damped least squares.
    pub damping: f64,
}

impl Avoidance {
    /// Checks the parameters and resolves link names (empty: every moving body with a
    /// collision shape) and the self-collision pairs for task `index`.
    pub fn new(
        model: &RobotModel,
        index: usize,
        links: &[String],
        obstacles: &[String],
        pairs: SelfPairs,
        gains: [f64; 5],
    ) -> Result<Self, ControlError> {
        let [activation, safety, kp, kd, damping] = gains;
        let field = |name: &str, message: &str| ControlError::Field {
            field: format!("tasks[{index}].{name}"),
            message: message.into(),
        };
        if !(safety.is_finite() && safety >= 0.0) {
            return Err(field("safety", "must be finite and ≥ 0"));
        }
        if !(activation.is_finite() && activation > safety) {
            return Err(field("activation", "must be finite and > safety"));
        }
        for (name, v) in [("kp", kp), ("kd", kd)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(field(name, "must be finite and ≥ 0"));
            }
        }
        if !(damping.is_finite() && damping > 0.0) {
            return Err(field("damping", "must be finite and > 0"));
        }
        let self_pairs = match pairs {
            SelfPairs::Reachable => self_collision_pairs(model, activation),
            SelfPairs::Listed(names) => listed_pairs(model, index, names)?,
        };
        if obstacles.is_empty() && self_pairs.is_empty() {
            return Err(field(
                "obstacles",
                "needs at least one obstacle, or self_collision = true or pairs (with a pair that can meet)",
            ));
        }
        Ok(Self {
            links: link_bodies(model, index, links)?,
            obstacles: obstacles.to_vec(),
            self_pairs,
            activation,
            safety,
            kp,
            kd,
            damping,
        })
    }

    /// Rows `m`: the obstacle pairs (links × obstacles), then the link–link pairs.
    pub fn pairs(&self) -> usize {
        self.obstacle_pairs() + self.self_pairs.len()
    }

    /// The rows of obstacle pairs: links × obstacles.
    pub fn obstacle_pairs(&self) -> usize {
        self.links.len() * self.obstacles.len()
    }

    /// `(body, obstacle)` of obstacle row `i < obstacle_pairs()` (row = link index ·
    /// obstacles + obstacle index).
    pub fn pair(&self, i: usize) -> (usize, usize) {
        let o = self.obstacles.len();
        (self.links[i / o], i % o)
    }

    /// `h(d)`: 1 at or below `d_s`, 0 at or beyond `d_a`, `1 − S((d − d_s)/(d_a − d_s))`
    /// between, `S(x) = x³(10 − 15x + 6x²)` (C² at both ends).
    pub fn activation(&self, d: f64) -> f64 {
        let x = ((d - self.safety) / (self.activation - self.safety)).clamp(0.0, 1.0);
        1.0 - x * x * x * (10.0 + x * (-15.0 + 6.0 * x))
    }
}

/// The self-collision pairs an avoidance task asks for.
#[derive(Clone, Copy, Debug)]
pub(crate) enum SelfPairs<'a> {
    /// `self_collision = true`: every pair that can come within the activation distance.
    Reachable,
    /// `pairs`: these (empty: none).
    Listed(&'a [[String; 2]]),
}

/// Body pairs of `names` (URDF link names): two different, non-adjacent links with
/// collision shapes each, no pair twice; lower body first.
fn listed_pairs(
    model: &RobotModel,
    index: usize,
    names: &[[String; 2]],
) -> Result<Vec<(usize, usize)>, ControlError> {
    let with_shape = |b: usize| model.collisions.iter().any(|s| s.body == b);
    let mut pairs = Vec::with_capacity(names.len());
    for (i, [a, b]) in names.iter().enumerate() {
        let bad = |message: String| ControlError::Field {
            field: format!("tasks[{index}].pairs[{i}]"),
            message,
        };
        let body = |name: &String| {
            model
                .frame_id(name)
                .map(|f| model.frames[f].body)
                .filter(|&b| with_shape(b))
                .ok_or_else(|| bad(format!("{name:?} is not a link with a collision shape")))
        };
        let (ba, bb) = (body(a)?, body(b)?);
        let pair = (ba.min(bb), ba.max(bb));
        if ba == bb {
            return Err(bad(format!(
                "{a:?} and {b:?} are one body: a link cannot collide with itself"
            )));
        }
        if pair.1 == pair.0 + 1 {
            return Err(bad(format!(
                "{a:?} and {b:?} are adjacent (joined by joint {}): their colliders overlap at the joint",
                pair.1
            )));
        }
        if pairs.contains(&pair) {
            return Err(bad(format!("the pair {a:?}, {b:?} is listed twice")));
        }
        pairs.push(pair);
    }
    Ok(pairs)
}

/// Body indices of `links` (names of URDF links); empty: every moving body with a collision
/// shape.
fn link_bodies(
    model: &RobotModel,
    index: usize,
    links: &[String],
) -> Result<Vec<usize>, ControlError> {
    let with_shape = |b: usize| model.collisions.iter().any(|s| s.body == b);
    if links.is_empty() {
        return Ok((1..model.bodies.len()).filter(|&b| with_shape(b)).collect());
    }
    let mut bodies = Vec::with_capacity(links.len());
    for name in links {
        let body = model
            .frame_id(name)
            .map(|f| model.frames[f].body)
            .filter(|&b| b > 0 && with_shape(b))
            .ok_or_else(|| ControlError::Field {
                field: format!("tasks[{index}].links"),
                message: format!("{name:?} is not a moving link with a collision shape"),
            })?;
        if !bodies.contains(&body) {
            bodies.push(body);
        }
    }
    Ok(bodies)
}

/// The per-step workspace of an avoidance task (m pairs, n joints).
#[derive(Clone, Debug)]
pub struct AvoidanceData {
    /// The geometry of every pair, as last set (m).
    pub geometry: Vec<PairGeometry>,
    /// Activation `h_i` of every pair at the last step (m).
    pub h: DVector<f64>,
    /// `ḋ_i` of every pair at the last step (m/s, m).
    pub distance_rate: DVector<f64>,
    /// `s_i`, what each row asks on top of the tasks above (m/s², m).
    pub s: DVector<f64>,
    /// `J̄ᵀH²J̄` (n×n).
    pub(crate) b: DMatrix<f64>,
    /// `J̄ᵀH²J̄ + λ²I`, then its Cholesky factor (n×n).
    pub(crate) chol: DMatrix<f64>,
    /// `(J̄ᵀH²J̄ + λ²I)⁻¹ J̄ᵀH²J̄` (n×n).
    pub(crate) p: DMatrix<f64>,
}

impl AvoidanceData {
    /// Zeroed buffers for `m` pairs on `n` joints, every pair far.
    pub(crate) fn new(m: usize, n: usize) -> Self {
        Self {
            geometry: vec![PairGeometry::FAR; m],
            h: DVector::zeros(m),
            distance_rate: DVector::zeros(m),
            s: DVector::zeros(m),
            b: DMatrix::zeros(n, n),
            chol: DMatrix::zeros(n, n),
            p: DMatrix::zeros(n, n),
        }
    }

    /// Whether any pair is active (`h > 0`).
    pub fn any_active(&self) -> bool {
        self.h.iter().any(|&h| h > 0.0)
    }
}

impl Kind for Avoidance {
    type Data = Box<AvoidanceData>;

    fn build(
        model: &RobotModel,
        index: usize,
        cfg: &TaskKind,
    ) -> Option<Result<Self, ControlError>> {
        let TaskKind::Avoidance {
            links,
            obstacles,
            self_collision,
            pairs,
            activation,
            safety,
            kp,
            kd,
            damping,
        } = cfg
        else {
            return None;
        };
        let damping = damping.unwrap_or(DEFAULT_AVOIDANCE_DAMPING);
        let gains = [*activation, *safety, *kp, *kd, damping];
        let pairs =
            match (*self_collision, pairs.is_empty()) {
                (true, false) => return Some(Err(ControlError::Field {
                    field: format!("tasks[{index}].pairs"),
                    message:
                        "give self_collision = true (every pair that can meet) or pairs, not both"
                            .into(),
                })),
                (true, true) => SelfPairs::Reachable,
                (false, _) => SelfPairs::Listed(pairs),
            };
        Some(Self::new(model, index, links, obstacles, pairs, gains))
    }

    fn rows(&self, _n: usize) -> usize {
        self.pairs()
    }

    fn reference(&self) -> ReferenceShape {
        ReferenceShape::None
    }

    fn data(&self, m: usize, n: usize) -> Box<AvoidanceData> {
        Box::new(AvoidanceData::new(m, n))
    }

    fn shape(&self) -> Shape {
        Shape::Avoidance
    }

    /// Avoidance is resolved at the acceleration level with the orthogonal projectors of the
    /// pseudo-inverse, and only a null-space impedance of Eq. (32) or (36) may sit below it:
    /// its projector `N_k` is continuous, not exact (a fully active row keeps
    /// `λ²/(σ² + λ²)` of its direction), so the inverse of a PD task below would re-amplify
    /// what the avoidance removed, and the stack of Eq. (23), (41) takes hard rows.
    fn check(&self, at: &Placement) -> Result<(), ControlError> {
        let k = at.index;
        if at.inverse != Some(InverseKind::Pseudo) {
            return Err(ControlError::Unsupported(format!(
                "{} (avoidance) needs the priority controller with inverse = \"pseudo\"",
                task_label(k)
            )));
        }
        let projected =
            |s: &Shape| matches!(s, Shape::Impedance(v) if *v != ImpedanceVariant::Eq41);
        match at.shapes[k + 1..].iter().position(|s| !projected(s)) {
            Some(i) => Err(ControlError::BadTaskOrder {
                task: k + 1 + i,
                reason: format!(
                    "below the avoidance {} only a null-space impedance of Eq. (32) or (36) may follow",
                    task_label(k)
                ),
            }),
            None => Ok(()),
        }
    }

    fn evaluate(
        &self,
        ad: &mut Box<AvoidanceData>,
        rows: Rows,
        ev: &mut Evaluation,
    ) -> Result<(), ControlError> {
        evaluate_pairs(self, ad, rows, ev);
        Ok(())
    }
}

/// `J`, drift, error `max(0, d_s − d)`, command `a_i` and activation of every row, at the
/// state in `data` (FK and its derivatives done). `j6` is a 6×n scratch.
fn evaluate_pairs(av: &Avoidance, ad: &mut AvoidanceData, rows: Rows, ev: &mut Evaluation) {
    let (model, data, j6) = (ev.model, ev.data, &mut *ev.j6);
    for i in 0..av.obstacle_pairs() {
        let (body, _) = av.pair(i);
        let g = &ad.geometry[i];
        ad.h[i] = av.activation(g.distance);
        rows.error[i] = (av.safety - g.distance).max(0.0);
        if ad.h[i] == 0.0 {
            rows.j.row_mut(i).fill(0.0);
            rows.bias[i] = 0.0;
            rows.command[i] = 0.0;
            ad.distance_rate[i] = 0.0;
            continue;
        }
        let offset = data.o_r[body].transpose() * (g.link_point - data.o_p[body]);
        let point = LinkPoint { body, offset };
        point_jacobian(model, data, &point, j6);
        let (n, m) = (&g.normal, &g.couple);
        for c in 0..j6.ncols() {
            rows.j[(i, c)] = n.x * j6[(0, c)]
                + n.y * j6[(1, c)]
                + n.z * j6[(2, c)]
                + m.x * j6[(3, c)]
                + m.y * j6[(4, c)]
                + m.z * j6[(5, c)];
        }
        let bias = point_bias_acceleration(data, &point);
        rows.bias[i] = n.dot(&bias.fixed_rows::<3>(0)) + m.dot(&bias.fixed_rows::<3>(3));
        let v = point_velocity(data, &point);
        let rate =
            n.dot(&(v.fixed_rows::<3>(0) - g.obstacle_velocity)) + m.dot(&v.fixed_rows::<3>(3));
        ad.distance_rate[i] = rate;
        rows.command[i] = av.kp * (av.safety - g.distance).max(0.0) - av.kd * rate.min(0.0);
    }
    evaluate_self_pairs(av, ad, rows, ev);
}

/// The link–link rows, after the obstacle rows: each the difference of the two closest
/// points' rows (the soft minimum on both sides).
fn evaluate_self_pairs(av: &Avoidance, ad: &mut AvoidanceData, rows: Rows, ev: &mut Evaluation) {
    let (model, data, j6) = (ev.model, ev.data, &mut *ev.j6);
    let first = av.obstacle_pairs();
    for (r, &(a, b)) in av.self_pairs.iter().enumerate() {
        let i = first + r;
        let g = &ad.geometry[i];
        ad.h[i] = av.activation(g.distance);
        rows.error[i] = (av.safety - g.distance).max(0.0);
        rows.j.row_mut(i).fill(0.0);
        rows.bias[i] = 0.0;
        rows.command[i] = 0.0;
        ad.distance_rate[i] = 0.0;
        if ad.h[i] == 0.0 {
            continue;
        }
        let n = g.normal;
        let sides = [
            (a, g.link_point, g.couple, 1.0),
            (b, g.other_point, g.other_couple, -1.0),
        ];
        let mut rate = 0.0;
        for (body, p, c, sign) in sides {
            let point = link_point(data, body, &p);
            point_jacobian(model, data, &point, j6);
            for col in 0..j6.ncols() {
                rows.j[(i, col)] += sign * project(j6, col, &n, &c);
            }
            let bias = point_bias_acceleration(data, &point);
            rows.bias[i] +=
                sign * (n.dot(&bias.fixed_rows::<3>(0)) + c.dot(&bias.fixed_rows::<3>(3)));
            let v = point_velocity(data, &point);
            rate += sign * (n.dot(&v.fixed_rows::<3>(0)) + c.dot(&v.fixed_rows::<3>(3)));
        }
        ad.distance_rate[i] = rate;
        rows.command[i] = av.kp * (av.safety - g.distance).max(0.0) - av.kd * rate.min(0.0);
    }
}

/// The point of `body` at the world position `p` (the state in `data`).
fn link_point(data: &Data, body: usize, p: &Vector3<f64>) -> LinkPoint {
    let offset = data.o_r[body].transpose() * (p - data.o_p[body]);
    LinkPoint { body, offset }
}

/// `nᵀ J_v + cᵀ J_ω` of column `col` of the 6×n point Jacobian `j6`.
fn project(j6: &DMatrix<f64>, col: usize, n: &Vector3<f64>, c: &Vector3<f64>) -> f64 {
    n.x * j6[(0, col)]
        + n.y * j6[(1, col)]
        + n.z * j6[(2, col)]
        + c.x * j6[(3, col)]
        + c.y * j6[(4, col)]
        + c.z * j6[(5, col)]
}
