//! The collision groups of the world: the robot's links collide with the obstacles only.

use rapier3d_f64::prelude::{Group, InteractionGroups, InteractionTestMode};

/// Collision group of the robot's link colliders.
pub(crate) const ROBOT_GROUP: Group = Group::GROUP_1;
/// Collision group of the obstacles that collide with the robot.
pub(crate) const OBSTACLE_GROUP: Group = Group::GROUP_2;

/// The interaction groups of a robot link collider: it meets obstacles, and other links
/// only with `self_collision` (the multibody then keeps adjacent links apart).
pub(crate) fn robot_groups(self_collision: bool) -> InteractionGroups {
    let filter = if self_collision {
        OBSTACLE_GROUP | ROBOT_GROUP
    } else {
        OBSTACLE_GROUP
    };
    InteractionGroups::new(ROBOT_GROUP, filter, InteractionTestMode::And)
}

/// The interaction groups of a colliding obstacle's part: it meets the robot's links, not
/// other obstacles.
pub(crate) fn obstacle_groups() -> InteractionGroups {
    InteractionGroups::new(OBSTACLE_GROUP, ROBOT_GROUP, InteractionTestMode::And)
}
