//! The samples of a planned trajectory as CSV (`craneplan plan --csv`, the workbench's
//! Files); the full record is core's trajectory file (`craneplan::planning::TrajectoryFile`).

use craneplan::planners::Trajectory;
use std::fmt::Write as _;

/// The samples as CSV: header `t,q1..q7,qd1..qd7[,u1,u2,u3,u4,u7]`, one row per sample
/// (SI units; the last row's controls are empty, there being one control fewer than samples).
pub fn trajectory_csv(t: &Trajectory) -> String {
    let mut out = String::from("t");
    for i in 1..=7 {
        let _ = write!(out, ",q{i}");
    }
    for i in 1..=7 {
        let _ = write!(out, ",qd{i}");
    }
    if t.u.is_some() {
        out.push_str(",u1,u2,u3,u4,u7");
    }
    out.push('\n');
    for k in 0..t.len() {
        let _ = write!(out, "{}", k as f64 * t.dt);
        for v in t.q[k].iter().chain(t.qd[k].iter()) {
            let _ = write!(out, ",{v}");
        }
        if let Some(u) = &t.u {
            match u.get(k) {
                Some(u) => u.iter().for_each(|v| {
                    let _ = write!(out, ",{v}");
                }),
                None => out.push_str(",,,,,"),
            }
        }
        out.push('\n');
    }
    out
}
