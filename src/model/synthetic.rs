//! Synthetic serial chains for scaling studies: URDF text of an n-joint arm.

use std::fmt::Write;

/// URDF of a serial chain of `n` revolute joints (links `link_0` … `link_n`, joints
/// `joint_1` … `joint_n`, a `tool` link on a fixed joint), built like the LWR: axes
/// alternating z, −y, z, y along a straight stack, 0.2 m apart, 2 kg → 0.5 kg links with
/// capsule-like inertia, limits ±170°, 100 N·m, 2 rad/s.
pub fn serial_chain_urdf(n: usize) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "<?xml version=\"1.0\"?>\n<robot name=\"chain{n}\">");
    for i in 0..=n {
        let m = 2.0 - 1.5 * i as f64 / n.max(1) as f64;
        let (ixx, izz) = (
            m * 0.2 * 0.2 / 12.0 + m * 0.06 * 0.06 / 4.0,
            m * 0.06 * 0.06 / 2.0,
        );
        let _ = writeln!(
            s,
            "  <link name=\"link_{i}\"><inertial><origin xyz=\"0 0.01 0.1\"/><mass value=\"{m}\"/>\
             <inertia ixx=\"{ixx}\" ixy=\"0\" ixz=\"0\" iyy=\"{ixx}\" iyz=\"0\" izz=\"{izz}\"/></inertial>\
             <collision><origin xyz=\"0 0 0.1\"/><geometry><capsule radius=\"0.05\" length=\"0.1\"/></geometry></collision></link>"
        );
    }
    for i in 1..=n {
        let axis = ["0 0 1", "0 -1 0", "0 0 1", "0 1 0"][(i - 1) % 4];
        let _ = writeln!(
            s,
            "  <joint name=\"joint_{i}\" type=\"revolute\"><parent link=\"link_{}\"/><child link=\"link_{i}\"/>\
             <origin xyz=\"0 0 0.2\"/><axis xyz=\"{axis}\"/>\
             <limit lower=\"-2.967\" upper=\"2.967\" effort=\"100\" velocity=\"2\"/></joint>",
            i - 1
        );
    }
    let _ = writeln!(
        s,
        "  <link name=\"tool\"/>\n  <joint name=\"tool_joint\" type=\"fixed\"><parent link=\"link_{n}\"/>\
         <child link=\"tool\"/><origin xyz=\"0 0 0.1\"/></joint>\n</robot>"
    );
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::RobotModel;

    #[test]
    fn chains_load_with_the_requested_size() {
        for n in [1, 7, 56] {
            let m = RobotModel::from_urdf_str(&serial_chain_urdf(n), "tool", "chain").unwrap();
            assert_eq!(m.nv(), n);
            assert!(m.warnings.is_empty());
        }
    }
}
