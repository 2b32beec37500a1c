//! The robot as a MuJoCo model (MJCF XML): the closed chains of the dynamics model of eqs. (1)–(3)
//! written for a general simulator.
//!
//! The model, body by body (every axis is the plane's normal z, every length in metres):
//!
//! - per leg i, `leg{i}_proximal`: at the base joint A_i, turned by the hinge `q{i}` whose value is
//!   the drive angle q_i itself (the arm lies along the body's x-axis, so q_i = 0 points it along
//!   the base frame's x-axis, as in eq. 22). Its centre of mass sits `proximal_com` along the arm;
//!   the drive's rotor inertia is the joint's `armature`, its viscous friction the joint's
//!   `damping` (both act on q_i, as in eq. 1);
//! - its child `leg{i}_distal`: at the elbow B_i (the proximal arm's end), turned by the hinge
//!   `leg{i}_elbow` whose value is phi_i - q_i (phi_i, the distal arm's absolute angle of eq. 16);
//!   its end carries the site `leg{i}_C`, the platform joint C_i;
//! - `platform`: free in the plane by the joints `x`, `y` (slides) and `psi` (a hinge), so that
//!   its frame is at E, turned by psi; the site `platform_C{i}` is its joint point b_i;
//! - the loops are closed by one equality constraint `leg{i}_closure` per leg, a `connect` of the
//!   sites `leg{i}_C` and `platform_C{i}` (MuJoCo enforces it softly: see `solref` below);
//! - the motors `drive1`..`driveN` apply the drive torques u_i \[N m\] to the joints `q{i}`, limited
//!   to the robot file's `torque_limit` (`ctrlrange`: MuJoCo clamps a larger control, as the
//!   simulation's saturation does; the dynamics of eq. 2 alone take any torque);
//! - the keyframe `home` is the robot assembled at rest at its home pose.
//!
//! Choices where MuJoCo needs more than the robot file says: the planar bodies' inertia about the
//! x- and y-axes is set equal to the one about z (no joint turns about them, so it has no effect;
//! MuJoCo only asks that the three satisfy the triangle inequality), and a mass or an inertia
//! below 1e-12 (kg, kg m^2) is written as 1e-12 (MuJoCo refuses massless or inertia-free moving
//! bodies). Contacts are off (the arms of a planar robot pass over each other), the integrator is
//! RK4 with a 0.2 ms step and the loop constraints are stiff (`solref` time constant 1 ms,
//! `solimp` 0.99–0.999). MuJoCo's constraints are soft: its acceleration at one instant differs
//! from eq. (2)'s by about 1 % of the constraint forces' share, but the violation settles within
//! milliseconds, and its motion under the same torques agrees with parakin's own plant to about
//! 1e-8 m over half a second (the tests of the Python package measure it).

use core::fmt::Write as _;

use crate::error::Result;
use crate::kinematics::inverse_kinematics;
use crate::math::{Real, wrap_angle};
use crate::model::Robot;
#[allow(unused_imports)]
use crate::prelude::*;

/// Radius of the drawn arms and joints \[m\] (geometry only: no mass, no contact).
const DRAW_RADIUS: Real = 0.01;

/// The smallest mass \[kg\] and inertia \[kg m^2\] written: MuJoCo refuses a moving body without.
const MIN_INERTIA: Real = 1e-12;

/// A platform joint this close to E \[m\] is drawn without an arm (MuJoCo refuses a capsule of
/// zero length).
const DRAW_MIN_LENGTH: Real = 1e-9;

/// The MJCF model of `robot` (see the module documentation for its bodies, joints and names).
///
/// ```
/// let robot = parakin::Robot::builtin("paper").unwrap();
/// let xml = parakin::files::mjcf::to_mjcf(&robot).unwrap();
/// assert!(xml.contains(r#"<body name="platform""#));
/// assert!(xml.contains(r#"<motor name="drive4""#));
/// assert!(xml.contains(r#"<key name="home""#));
/// ```
///
/// # Errors
///
/// None for a robot built by [`Robot::new`] (it assembles at its home pose); the inverse
/// kinematics' error otherwise.
pub fn to_mjcf(robot: &Robot) -> Result<String> {
    let home = robot.home();
    let ik = inverse_kinematics(robot, &home)?;
    let mut x = String::new();
    let w = &mut x;
    write_header(w, robot);
    write_legs(w, robot);
    write_platform(w, robot);
    write_constraints(w, robot);
    write_keyframe(w, &ik, &home);
    Ok(x)
}

// write! to a String cannot fail: the results below are dropped.

/// The comments, the compiler's and the simulator's options and the defaults, then `<worldbody>`.
fn write_header(w: &mut String, robot: &Robot) {
    let g = robot.gravity();
    let _ = writeln!(
        w,
        "<!-- A parakin robot as a MuJoCo model ({} legs; the model's name is the robot's). -->",
        robot.n_legs()
    );
    let _ = writeln!(
        w,
        "<!-- Joint q{{i}} is drive i's angle q_i [rad], leg{{i}}_elbow is phi_i - q_i, x/y/psi the platform's pose; motors drive{{i}} take torques [N m]. -->"
    );
    let _ = writeln!(w, "<mujoco model=\"{}\">", escape(robot.name()));
    let _ = writeln!(w, "  <compiler angle=\"radian\" inertiafromgeom=\"false\" autolimits=\"true\"/>");
    let _ = writeln!(w, "  <option timestep=\"0.0002\" integrator=\"RK4\" gravity=\"{} {} 0\">", g.x, g.y);
    let _ = writeln!(w, "    <flag contact=\"disable\"/>");
    let _ = writeln!(w, "  </option>");
    let _ = writeln!(w, "  <default>");
    let _ = writeln!(w, "    <geom contype=\"0\" conaffinity=\"0\" rgba=\"0.6 0.6 0.7 1\"/>");
    let _ = writeln!(w, "    <equality solref=\"0.001 1\" solimp=\"0.99 0.999 0.001\"/>");
    let _ = writeln!(w, "  </default>");
    let _ = writeln!(w, "  <worldbody>");
}

/// Each leg: the proximal arm on its drive's hinge at the base, the distal arm on the elbow.
fn write_legs(w: &mut String, robot: &Robot) {
    for (i, leg) in robot.legs().iter().enumerate() {
        let n = i + 1;
        let d = &leg.dynamics;
        let _ = writeln!(w, "    <body name=\"leg{n}_proximal\" pos=\"{} {} 0\">", leg.base.x, leg.base.y);
        let _ = writeln!(
            w,
            "      <joint name=\"q{n}\" type=\"hinge\" axis=\"0 0 1\" armature=\"{}\" damping=\"{}\"/>",
            d.rotor_inertia, d.friction
        );
        let proximal = Arm {
            com: d.proximal_com,
            mass: d.proximal_mass,
            inertia: d.proximal_inertia,
            length: leg.proximal,
            radius: DRAW_RADIUS,
            colour: "",
        };
        proximal.write(w, "      ");
        let _ = writeln!(w, "      <body name=\"leg{n}_distal\" pos=\"{} 0 0\">", leg.proximal);
        let _ = writeln!(w, "        <joint name=\"leg{n}_elbow\" type=\"hinge\" axis=\"0 0 1\"/>");
        let distal = Arm {
            com: d.distal_com,
            mass: d.distal_mass,
            inertia: d.distal_inertia,
            length: leg.distal,
            radius: DRAW_RADIUS * 0.8,
            colour: " rgba=\"0.4 0.6 0.8 1\"",
        };
        distal.write(w, "        ");
        let _ = writeln!(w, "        <site name=\"leg{n}_C\" pos=\"{} 0 0\"/>", leg.distal);
        let _ = writeln!(w, "      </body>");
        let _ = writeln!(w, "    </body>");
    }
}

/// The platform on its x, y and psi joints, with its joint sites and drawing; `</worldbody>`.
fn write_platform(w: &mut String, robot: &Robot) {
    let p = robot.platform();
    let inertia = |i: Real| i.max(MIN_INERTIA);
    let ip = inertia(p.inertia);
    let _ = writeln!(w, "    <body name=\"platform\">");
    let _ = writeln!(w, "      <joint name=\"x\" type=\"slide\" axis=\"1 0 0\"/>");
    let _ = writeln!(w, "      <joint name=\"y\" type=\"slide\" axis=\"0 1 0\"/>");
    let _ = writeln!(w, "      <joint name=\"psi\" type=\"hinge\" axis=\"0 0 1\"/>");
    let _ = writeln!(
        w,
        "      <inertial pos=\"{} {} 0\" mass=\"{}\" diaginertia=\"{ip} {ip} {ip}\"/>",
        p.com.x,
        p.com.y,
        inertia(p.mass)
    );
    for (i, leg) in robot.legs().iter().enumerate() {
        let n = i + 1;
        let _ = writeln!(
            w,
            "      <site name=\"platform_C{n}\" pos=\"{} {} 0\"/>",
            leg.platform.x, leg.platform.y
        );
        if leg.platform.norm() > DRAW_MIN_LENGTH {
            let _ = writeln!(
                w,
                "      <geom type=\"capsule\" fromto=\"0 0 0 {} {} 0\" size=\"{}\" rgba=\"0.8 0.5 0.2 1\"/>",
                leg.platform.x,
                leg.platform.y,
                DRAW_RADIUS * 1.2
            );
        }
    }
    let _ = writeln!(w, "    </body>");
    let _ = writeln!(w, "  </worldbody>");
}

/// The loop closures (each leg's elbow end on its platform joint) and the drives' motors.
fn write_constraints(w: &mut String, robot: &Robot) {
    let _ = writeln!(w, "  <equality>");
    for n in 1..=robot.n_legs() {
        let _ =
            writeln!(w, "    <connect name=\"leg{n}_closure\" site1=\"leg{n}_C\" site2=\"platform_C{n}\"/>");
    }
    let _ = writeln!(w, "  </equality>");
    let _ = writeln!(w, "  <actuator>");
    for (i, leg) in robot.legs().iter().enumerate() {
        let n = i + 1;
        let limit = leg.dynamics.torque_limit;
        // Robot::new keeps every torque limit positive and finite
        let _ = writeln!(
            w,
            "    <motor name=\"drive{n}\" joint=\"q{n}\" gear=\"1\" ctrlrange=\"{} {limit}\"/>",
            -limit
        );
    }
    let _ = writeln!(w, "  </actuator>");
}

/// The home pose as a keyframe and the end of the model.
fn write_keyframe(w: &mut String, ik: &crate::kinematics::InverseKinematics, home: &crate::math::Pose) {
    // qpos in the order the joints appear: per leg q_i and phi_i - q_i, then x, y, psi
    let mut qpos: Vec<String> = Vec::with_capacity(2 * ik.legs.len() + 3);
    for l in &ik.legs {
        qpos.push(format!("{}", l.q));
        qpos.push(format!("{}", wrap_angle(l.phi - l.q)));
    }
    qpos.extend([home.x, home.y, home.z].iter().map(|v| format!("{v}")));
    let _ = writeln!(w, "  <keyframe>");
    let _ = writeln!(w, "    <key name=\"home\" qpos=\"{}\"/>", qpos.join(" "));
    let _ = writeln!(w, "  </keyframe>");
    let _ = writeln!(w, "</mujoco>");
}

/// An arm's `inertial` (its centre of mass `com` along the body's x-axis, `mass`, the inertia about
/// z on every axis) and its drawing, a capsule of `length` and `radius`.
struct Arm<'a> {
    com: Real,
    mass: Real,
    inertia: Real,
    length: Real,
    radius: Real,
    /// Extra attributes of the capsule (its colour), or "".
    colour: &'a str,
}

impl Arm<'_> {
    /// The arm's elements at indentation `indent`.
    fn write(&self, w: &mut String, indent: &str) {
        let (com, length, radius, colour) = (self.com, self.length, self.radius, self.colour);
        let (m, i) = (self.mass.max(MIN_INERTIA), self.inertia.max(MIN_INERTIA));
        let _ = writeln!(w, "{indent}<inertial pos=\"{com} 0 0\" mass=\"{m}\" diaginertia=\"{i} {i} {i}\"/>");
        let _ = writeln!(
            w,
            "{indent}<geom type=\"capsule\" fromto=\"0 0 0 {length} 0 0\" size=\"{radius}\"{colour}/>"
        );
    }
}

/// `text` with XML's special characters escaped and the control characters that XML cannot hold
/// replaced by U+FFFD (a robot's name is the user's).
fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '\t' | '\n' | '\r' => out.push(c),
            c if c.is_control() && (c as u32) < 0x20 => out.push('\u{fffd}'),
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c => out.push(c),
        }
    }
    out
}
