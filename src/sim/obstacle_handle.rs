//! [`ObstacleHandle`]: how a caller names an obstacle of a [`SimWorld`](super::SimWorld).

/// An obstacle of a [`SimWorld`](super::SimWorld), returned by
/// [`SimWorld::add_obstacle`](super::SimWorld::add_obstacle) and taken by every method that
/// reads or drives one (Rapier's sets-and-handles style: the world owns the obstacle, the
/// caller keeps its handle).
///
/// Obstacles are never removed, so a handle stays valid for the world's life. Its
/// [`index`](ObstacleHandle::index) is the order of addition, from 0: the position of the
/// obstacle in a scene's `[[obstacles]]`, in the recording's snapshots and in the safety
/// figures.
///
/// # Examples
///
/// ```
/// use nalgebra::Isometry3;
/// use nullspace::model::RobotModel;
/// use nullspace::sim::{EngineConfig, ObstacleMode, ObstaclePart, ObstacleSpec, SimWorld};
///
/// let model = RobotModel::from_urdf_file("robots/lwr4.urdf", "tool")?;
/// let mut sim = SimWorld::new(&model, &EngineConfig::default())?;
/// let ball = ObstacleSpec::new("ball", ObstacleMode::Virtual)
///     .part(ObstaclePart::sphere("ball", 0.05))
///     .pose(Isometry3::translation(0.5, 0.0, 0.2));
/// let ball = sim.add_obstacle(ball)?;
/// assert_eq!(ball.index(), 0);
/// assert_eq!(sim.obstacle_handles().collect::<Vec<_>>(), [ball]);
/// assert!((sim.obstacle_pose(ball)?.translation.x - 0.5).abs() < 1e-12);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ObstacleHandle(pub(crate) usize);

impl ObstacleHandle {
    /// The obstacle's position in the order of addition (0-based).
    pub fn index(self) -> usize {
        self.0
    }
}
