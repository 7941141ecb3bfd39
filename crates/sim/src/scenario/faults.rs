//! `[[faults]]` entries, checked and resolved into fault specs.

use super::validate::*;
use super::*;

pub(super) fn fault_of(
    src: &Source<'_>,
    i: usize,
    f: &RawFault,
    n: usize,
) -> Result<FaultSpec, ScenarioError> {
    let key = |k: &str| format!("faults[{i}].{k}");
    let duration = match f.duration {
        Some(d) => Some(positive(src, &key("duration"), d)?),
        None => None,
    };
    let needs_duration = |what: &str| {
        duration.ok_or_else(|| src.err(&key("duration"), format!("a {what} needs a duration, s")))
    };
    let kind = match f.kind.as_str() {
        "crash" => FaultKind::Crash,
        "stall" => FaultKind::Stall,
        "gps_outage" => FaultKind::GpsOutage,
        "gps_bias" => {
            let b = f
                .bias
                .ok_or_else(|| src.err(&key("bias"), "a gps_bias needs bias = [x, y], m"))?;
            if !b.iter().all(|v| v.is_finite() && v.abs() <= MAX_COORD_M) {
                return Err(src.err(
                    &key("bias"),
                    format!(
                        "[{}, {}]: each must be finite and within {MAX_COORD_M} m",
                        b[0], b[1]
                    ),
                ));
            }
            FaultKind::GpsBias(Vec2::new(b[0], b[1]))
        }
        "slip_burst" => FaultKind::SlipBurst(non_negative(
            src,
            &key("factor"),
            f.factor.unwrap_or(100.0),
        )?),
        other => {
            return Err(src.err(
                &key("kind"),
                format!(
                    "unknown fault {other:?}; known: crash, stall, gps_outage, gps_bias, slip_burst"
                ),
            ))
        }
    };
    let duration = match kind {
        FaultKind::Crash => {
            if duration.is_some() {
                return Err(src.err(&key("duration"), "a crash lasts for good: no duration"));
            }
            f64::INFINITY
        }
        FaultKind::GpsBias(_) => duration.unwrap_or(f64::INFINITY),
        FaultKind::Stall => needs_duration("stall")?,
        FaultKind::GpsOutage => needs_duration("gps_outage")?,
        FaultKind::SlipBurst(_) => needs_duration("slip_burst")?,
    };
    let robots = match (f.robot, &f.robots, f.count) {
        (Some(r), None, None) => FaultRobots::List(vec![r]),
        (None, Some(RawRobots::List(l)), None) => FaultRobots::List(l.clone()),
        (None, Some(RawRobots::Word(w)), None) if w == "all" => FaultRobots::All,
        (None, Some(RawRobots::Word(w)), None) => {
            return Err(src.err(
                &key("robots"),
                format!("{w:?}: expected a list of robot ids or \"all\""),
            ))
        }
        (None, None, Some(c)) => {
            if c == 0 || c > n {
                return Err(src.err(
                    &key("count"),
                    format!("{c} robots: must be in 1..={n} (the scenario has {n})"),
                ));
            }
            FaultRobots::Random(c)
        }
        (None, None, None) => {
            return Err(src.err(
                &key("kind"),
                "say whom it strikes: robot = id, robots = [ids] or \"all\", or count = N",
            ))
        }
        _ => return Err(src.err(&key("robot"), "give only one of robot, robots and count")),
    };
    if let FaultRobots::List(l) = &robots {
        if let Some(&bad) = l.iter().find(|&&r| r as usize >= n) {
            return Err(src.err(
                &key(if f.robot.is_some() { "robot" } else { "robots" }),
                format!("robot {bad} does not exist (ids are 0..{n})"),
            ));
        }
    }
    let time = match (f.at, f.between) {
        (Some(t), None) => FaultTime::At(non_negative(src, &key("at"), t)?),
        (None, Some([a, b])) => {
            let a = non_negative(src, &key("between"), a)?;
            let b = non_negative(src, &key("between"), b)?;
            if b < a {
                return Err(src.err(
                    &key("between"),
                    format!("[{a}, {b}]: the end is before the start"),
                ));
            }
            FaultTime::Between(a, b)
        }
        (None, None) => {
            return Err(src.err(&key("kind"), "say when: at = t or between = [a, b], s"))
        }
        _ => return Err(src.err(&key("at"), "give only one of at and between")),
    };
    Ok(FaultSpec {
        kind,
        robots,
        time,
        duration,
    })
}
