//! Validation of a parsed scenario: names, ids, limits, finite coordinates, shapes, walks and
//! robot starts, each refused with the line and the field named.

use std::collections::{BTreeMap, HashSet};

use schemas::common::{Platform, Pose2};
use toml::Spanned;

use crate::{Obstacles, PoseSpec, Scenario, ScenarioError, limits};

impl Scenario {
    /// Counts beyond [`limits`] are refused at the first element too many.
    fn check_limits(&self, file: &str, text: &str) -> Result<(), ScenarioError> {
        let over = |what: &str, n: usize, max: usize, span: std::ops::Range<usize>| {
            (n > max).then(|| ScenarioError {
                file: file.into(),
                line: line_of(text, span.start),
                field: format!("{what}[{max}]"),
                message: format!("{n} {what}s: a scenario may have at most {max}"),
            })
        };
        let counted = [
            over("robot", self.robots.len(), limits::MAX_ROBOTS, {
                self.robots
                    .get(limits::MAX_ROBOTS)
                    .map_or(0..0, |r| r.name.span())
            }),
            over("object", self.objects.len(), limits::MAX_OBJECTS, {
                self.objects
                    .get(limits::MAX_OBJECTS)
                    .map_or(0..0, |o| o.id.span())
            }),
            over("region", self.regions.len(), limits::MAX_REGIONS, {
                self.regions
                    .get(limits::MAX_REGIONS)
                    .map_or(0..0, |r| r.id.span())
            }),
            over("waypoint", self.waypoints.len(), limits::MAX_WAYPOINTS, {
                self.waypoints
                    .get(limits::MAX_WAYPOINTS)
                    .map_or(0..0, |w| w.id.span())
            }),
            over("person", self.people.len(), limits::MAX_PEOPLE, {
                self.people
                    .get(limits::MAX_PEOPLE)
                    .map_or(0..0, |p| p.id.span())
            }),
        ];
        if let Some(e) = counted.into_iter().flatten().next() {
            return Err(e);
        }
        let points = |field: String, n: usize, span: std::ops::Range<usize>| {
            (n > limits::MAX_POINTS).then(|| ScenarioError {
                file: file.into(),
                line: line_of(text, span.start),
                field,
                message: format!("{n} points: at most {}", limits::MAX_POINTS),
            })
        };
        for (i, r) in self.regions.iter().enumerate() {
            if let Some(e) = points(
                format!("region[{i}].polygon"),
                r.polygon.get_ref().len(),
                r.polygon.span(),
            ) {
                return Err(e);
            }
        }
        for (i, p) in self.people.iter().enumerate() {
            if let Some(e) = points(format!("person[{i}].path"), p.path.len(), p.id.span()) {
                return Err(e);
            }
        }
        Ok(())
    }

    /// Every check in turn; the first failure is the error.
    pub(crate) fn validate(&self, file: &str, text: &str) -> Result<(), ScenarioError> {
        let at = At { file, text };
        if let Err(e) = schemas::keys::check_name(&self.name) {
            return Err(at.err(0..0, "name".into(), format!("{:?}: {e}", self.name)));
        }
        self.check_limits(file, text)?;
        self.check_robot_names(&at)?;
        self.check_ids(&at)?;
        self.check_finite(&at)?;
        self.check_shapes(&at)?;
        self.check_walks(&at)?;
        self.check_robot_starts(&at)
    }

    fn check_robot_names(&self, at: &At) -> Result<(), ScenarioError> {
        let mut robot_names = HashSet::new();
        for (i, r) in self.robots.iter().enumerate() {
            let name = r.name.get_ref();
            if let Err(e) = schemas::keys::check_name(name) {
                return Err(at.err(
                    r.name.span(),
                    format!("robot[{i}].name"),
                    format!("{name:?} cannot be a robot name: {e}"),
                ));
            }
            if !robot_names.insert(name.clone()) {
                return Err(at.err(
                    r.name.span(),
                    format!("robot[{i}].name"),
                    format!("duplicate robot name {name:?}"),
                ));
            }
        }
        Ok(())
    }

    /// Object, region, waypoint and person ids share one space: a reference names one thing.
    fn check_ids(&self, at: &At) -> Result<(), ScenarioError> {
        let mut ids = HashSet::new();
        let mut check_id = |id: &Spanned<String>, field: String| {
            if id.get_ref().is_empty() {
                return Err(at.err(id.span(), field, "id must not be empty".into()));
            }
            if !ids.insert(id.get_ref().clone()) {
                return Err(at.err(id.span(), field, format!("duplicate id {:?}", id.get_ref())));
            }
            Ok(())
        };
        for (i, o) in self.objects.iter().enumerate() {
            check_id(&o.id, format!("object[{i}].id"))?;
        }
        for (i, r) in self.regions.iter().enumerate() {
            check_id(&r.id, format!("region[{i}].id"))?;
        }
        for (i, w) in self.waypoints.iter().enumerate() {
            check_id(&w.id, format!("waypoint[{i}].id"))?;
        }
        for (i, p) in self.people.iter().enumerate() {
            check_id(&p.id, format!("person[{i}].id"))?;
        }
        Ok(())
    }

    /// Every coordinate is a finite number: a NaN or an infinity would load and then poison
    /// every distance computed from it.
    fn check_finite(&self, at: &At) -> Result<(), ScenarioError> {
        let finite = |p: &PoseSpec| p.x.is_finite() && p.y.is_finite() && p.yaw.is_finite();
        let points = |ps: &[[f64; 2]]| ps.iter().all(|q| q[0].is_finite() && q[1].is_finite());
        let not_finite = |span, field| {
            Err(at.err(
                span,
                field,
                "every coordinate must be a finite number of metres (and yaw of radians)".into(),
            ))
        };
        for (i, r) in self.robots.iter().enumerate() {
            if !finite(r.pose.get_ref()) {
                return not_finite(r.pose.span(), format!("robot[{i}].pose"));
            }
        }
        for (i, o) in self.objects.iter().enumerate() {
            if !finite(&o.pose) {
                return not_finite(o.id.span(), format!("object[{i}].pose"));
            }
        }
        for (i, w) in self.waypoints.iter().enumerate() {
            if !finite(&w.pose) {
                return not_finite(w.id.span(), format!("waypoint[{i}].pose"));
            }
        }
        for (i, p) in self.people.iter().enumerate() {
            if !finite(&p.pose) || !points(&p.path) {
                return not_finite(p.id.span(), format!("person[{i}].pose"));
            }
        }
        for (i, r) in self.regions.iter().enumerate() {
            if !points(r.polygon.get_ref()) {
                return not_finite(r.polygon.span(), format!("region[{i}].polygon"));
            }
        }
        Ok(())
    }

    /// Objects' sizes are positive; regions are polygons with an area.
    fn check_shapes(&self, at: &At) -> Result<(), ScenarioError> {
        for (i, o) in self.objects.iter().enumerate() {
            if let Some(size) = &o.size {
                let s = size.get_ref();
                if !(s.x > 0.0 && s.y > 0.0 && s.x.is_finite() && s.y.is_finite()) {
                    return Err(at.err(
                        size.span(),
                        format!("object[{i}].size"),
                        "both extents must be positive metres".into(),
                    ));
                }
            }
        }
        for (i, r) in self.regions.iter().enumerate() {
            let poly = r.polygon.get_ref();
            if poly.len() < 3 {
                return Err(at.err(
                    r.polygon.span(),
                    format!("region[{i}].polygon"),
                    format!("a polygon needs at least 3 points, got {}", poly.len()),
                ));
            }
            if polygon_area(poly).abs() < 1e-9 {
                return Err(at.err(
                    r.polygon.span(),
                    format!("region[{i}].polygon"),
                    "the polygon has no area".into(),
                ));
            }
        }
        Ok(())
    }

    /// People walk at a positive speed, and a walk that waits for a robot says how near.
    fn check_walks(&self, at: &At) -> Result<(), ScenarioError> {
        for (i, p) in self.people.iter().enumerate() {
            if !(p.speed > 0.0 && p.speed.is_finite()) {
                return Err(at.err(
                    p.id.span(),
                    format!("person[{i}].speed"),
                    "speed must be positive".into(),
                ));
            }
            if let Some(start) = &p.start {
                let st = start.get_ref();
                if !(st.robot_within > 0.0 && st.robot_within.is_finite()) {
                    return Err(at.err(
                        start.span(),
                        format!("person[{i}].start.robot_within"),
                        "a distance in metres, greater than zero".into(),
                    ));
                }
                if !(st.after >= 0.0 && st.after.is_finite()) {
                    return Err(at.err(
                        start.span(),
                        format!("person[{i}].start.after"),
                        "seconds, zero or more".into(),
                    ));
                }
            }
        }
        Ok(())
    }

    /// No robot starts inside an object's footprint or a building: the simulator would hold
    /// it there, blocked, for the whole run.
    fn check_robot_starts(&self, at: &At) -> Result<(), ScenarioError> {
        let obstacles = Obstacles::from_scenario(self);
        for (i, r) in self.robots.iter().enumerate() {
            let platform = Platform::from(r.platform);
            let pose = Pose2::from(*r.pose.get_ref());
            if let Some(what) = obstacles.colliding(pose.position(), platform.limits().radius) {
                return Err(at.err(
                    r.pose.span(),
                    format!("robot[{i}].pose"),
                    format!("robot {:?} starts inside {what}", r.name.get_ref()),
                ));
            }
        }
        Ok(())
    }
}

/// Where errors point: the file's name and its text, to turn a byte span into a line.
struct At<'a> {
    file: &'a str,
    text: &'a str,
}

impl At<'_> {
    fn err(&self, span: std::ops::Range<usize>, field: String, message: String) -> ScenarioError {
        ScenarioError {
            file: self.file.into(),
            line: line_of(self.text, span.start),
            field,
            message,
        }
    }
}

pub(crate) fn line_of(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())]
        .bytes()
        .filter(|b| *b == b'\n')
        .count()
        + 1
}

/// Best effort at naming the field at `offset`: the key on that line, inside its table.
pub(crate) fn field_at(text: &str, offset: Option<usize>) -> String {
    let Some(offset) = offset else {
        return "(document)".into();
    };
    let before = &text[..offset.min(text.len())];
    let line_start = before.rfind('\n').map(|i| i + 1).unwrap_or(0);
    let line_end = text[line_start..]
        .find('\n')
        .map(|i| line_start + i)
        .unwrap_or(text.len());
    let line = &text[line_start..line_end];
    let mut table = String::new();
    let mut counts: BTreeMap<String, usize> = BTreeMap::new();
    for l in text[..line_end].lines() {
        let t = l.trim();
        if let Some(name) = t.strip_prefix("[[").and_then(|r| r.split("]]").next()) {
            let n = counts.entry(name.trim().to_string()).or_insert(0);
            table = format!("{}[{}]", name.trim(), n);
            *n += 1;
        } else if let Some(name) = t.strip_prefix('[').and_then(|r| r.split(']').next()) {
            table = name.trim().to_string();
        }
    }
    let key = line
        .split('=')
        .next()
        .map(str::trim)
        .filter(|k| !k.is_empty() && !k.starts_with('['));
    match (table.is_empty(), key) {
        (true, Some(k)) => k.to_string(),
        (false, Some(k)) => format!("{table}.{k}"),
        (false, None) => table,
        (true, None) => "(document)".into(),
    }
}

fn polygon_area(poly: &[[f64; 2]]) -> f64 {
    let n = poly.len();
    (0..n)
        .map(|i| {
            let (a, b) = (poly[i], poly[(i + 1) % n]);
            a[0] * b[1] - b[0] * a[1]
        })
        .sum::<f64>()
        / 2.0
}
