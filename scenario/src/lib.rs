//! Scenario and map files: TOML, documented in `docs/scenario.md`.
//!
//! A scenario sets up a world: robots, objects, regions, waypoints and people. The simulator
//! plays it; the world model loads its map knowledge (`world-model-service --map`,
//! `operator-hub serve --map`); grounding's offline tools build their worlds from it. None of
//! them needs the others to read one, so the format lives here, apart from the simulator.
//!
//! Loading is strict: unknown fields, wrong types, duplicate ids, malformed polygons and robots
//! that start inside an obstacle are all refused with the line and the field named, because a
//! silently misread scenario wastes a field team's afternoon.
//!
//! # Layout
//! - this file: the format's types, [`Scenario::load`] / [`Scenario::parse`], [`limits`], and
//!   [`Scenario::map_knowledge`].
//! - `validate`: every check a parsed scenario must pass, with its line and field.
//! - [`obstacles`]: the scenario's obstacles as collision shapes ([`Obstacles`]).

pub mod obstacles;
mod validate;

pub use obstacles::Obstacles;

use std::collections::BTreeMap;
use std::path::Path;

use schemas::common::{Platform, Pose2, Vec2};
use schemas::world::{Category, Geometry, Source, WorldObject};
use serde::Deserialize;
use toml::Spanned;
use uuid::Uuid;

/// How big a scenario may be (docs/scenario.md, "Limits"). Beyond them loading is refused:
/// a file of 10^6 objects took 15 s and 4 GB to parse, and grounding must answer within its
/// budget for every world a scenario can make (5,000 objects: 0.2–0.4 s a command,
/// `grounding-service ground` on a generated scenario; see the grounding tests).
pub mod limits {
    /// The file itself, read before any parsing.
    pub const MAX_BYTES: u64 = 4 << 20;
    pub const MAX_OBJECTS: usize = 5_000;
    pub const MAX_REGIONS: usize = 1_000;
    pub const MAX_WAYPOINTS: usize = 1_000;
    pub const MAX_PEOPLE: usize = 500;
    pub const MAX_ROBOTS: usize = 100;
    /// Corners of one region's polygon, and points of one person's walk.
    pub const MAX_POINTS: usize = 1_000;
}

/// A scenario that could not be loaded: where, which field, and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file}:{line}: {field}: {message}")]
pub struct ScenarioError {
    pub file: String,
    /// 1-based line of the offending value (0 when the file could not be read).
    pub line: usize,
    /// Path of the offending field, e.g. `robot[1].platform`.
    pub field: String,
    pub message: String,
}

#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PoseSpec {
    pub x: f64,
    pub y: f64,
    #[serde(default)]
    pub yaw: f64,
}

impl From<PoseSpec> for Pose2 {
    fn from(p: PoseSpec) -> Self {
        Pose2::new(p.x, p.y, p.yaw)
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SizeSpec {
    pub x: f64,
    pub y: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
pub enum PlatformName {
    #[serde(rename = "husky")]
    Husky,
    #[serde(rename = "husky-ur5")]
    HuskyUr5,
    #[serde(rename = "roman")]
    Roman,
}

impl From<PlatformName> for Platform {
    fn from(p: PlatformName) -> Self {
        match p {
            PlatformName::Husky => Platform::Husky,
            PlatformName::HuskyUr5 => Platform::HuskyUr5,
            PlatformName::Roman => Platform::Roman,
        }
    }
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotSpec {
    pub name: Spanned<String>,
    pub platform: PlatformName,
    pub pose: Spanned<PoseSpec>,
    /// The robot is in the scene from the start but switched off: its agent joins the fleet
    /// only when a script says `!join NAME`.
    #[serde(default)]
    pub joins_later: bool,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectSpec {
    pub id: Spanned<String>,
    #[serde(rename = "type")]
    pub object_type: String,
    pub subtype: Option<String>,
    pub pose: PoseSpec,
    pub size: Option<Spanned<SizeSpec>>,
    pub color: Option<String>,
    /// Hidden properties, known to the simulator only.
    #[serde(default)]
    pub truth: BTreeMap<String, bool>,
    /// Prior knowledge: in the world model from the start, not only once perceived.
    #[serde(default)]
    pub known: bool,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RegionSpec {
    pub id: Spanned<String>,
    #[serde(rename = "type")]
    pub region_type: String,
    pub polygon: Spanned<Vec<[f64; 2]>>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WaypointSpec {
    pub id: Spanned<String>,
    pub pose: PoseSpec,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PersonSpec {
    pub id: Spanned<String>,
    pub pose: PoseSpec,
    /// A scripted walk: waypoints visited in order, then the person stays at the last one.
    #[serde(default)]
    pub path: Vec<[f64; 2]>,
    /// Walking speed along `path`, m/s.
    #[serde(default = "default_walk_speed")]
    pub speed: f64,
    /// When the walk starts; without it, at once.
    #[serde(default)]
    pub start: Option<Spanned<StartSpec>>,
}

/// A walk that waits for a robot: the person stands until a robot comes within
/// `robot_within` metres of them, then sets off `after` seconds later (paper §5.3: the
/// teammate waits for the robot, says "follow me", and walks).
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StartSpec {
    pub robot_within: f64,
    #[serde(default)]
    pub after: f64,
}

fn default_walk_speed() -> f64 {
    1.0
}

/// A parsed and validated scenario.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    pub name: String,
    /// Free text for people.
    #[serde(default)]
    pub description: String,
    /// Default random seed (the `--seed` flag overrides it).
    #[serde(default)]
    pub seed: u64,
    #[serde(default, rename = "robot")]
    pub robots: Vec<RobotSpec>,
    #[serde(default, rename = "object")]
    pub objects: Vec<ObjectSpec>,
    #[serde(default, rename = "region")]
    pub regions: Vec<RegionSpec>,
    #[serde(default, rename = "waypoint")]
    pub waypoints: Vec<WaypointSpec>,
    #[serde(default, rename = "person")]
    pub people: Vec<PersonSpec>,
}

impl Scenario {
    /// Reads and validates a scenario file.
    pub fn load(path: &Path) -> Result<Scenario, ScenarioError> {
        let file = path.display().to_string();
        let too_big = |len: u64| ScenarioError {
            file: file.clone(),
            line: 0,
            field: "(file)".into(),
            message: format!(
                "{len} bytes: a scenario may have at most {} bytes",
                limits::MAX_BYTES
            ),
        };
        if let Ok(meta) = std::fs::metadata(path)
            && meta.len() > limits::MAX_BYTES
        {
            return Err(too_big(meta.len()));
        }
        let text = std::fs::read_to_string(path).map_err(|e| ScenarioError {
            file: file.clone(),
            line: 0,
            field: "(file)".into(),
            message: e.to_string(),
        })?;
        Scenario::parse(&file, &text)
    }

    /// Parses and validates scenario text; `file` is used in error messages.
    pub fn parse(file: &str, text: &str) -> Result<Scenario, ScenarioError> {
        if text.len() as u64 > limits::MAX_BYTES {
            return Err(ScenarioError {
                file: file.into(),
                line: 0,
                field: "(file)".into(),
                message: format!(
                    "{} bytes: a scenario may have at most {} bytes",
                    text.len(),
                    limits::MAX_BYTES
                ),
            });
        }
        let scenario: Scenario = toml::from_str(text).map_err(|e| {
            let line = e
                .span()
                .map(|s| validate::line_of(text, s.start))
                .unwrap_or(0);
            ScenarioError {
                file: file.into(),
                line,
                field: validate::field_at(text, e.span().map(|s| s.start)),
                message: e.message().trim().to_string(),
            }
        })?;
        scenario.validate(file, text)?;
        Ok(scenario)
    }

    /// The world-model objects this scenario gives as map knowledge: regions, waypoints and
    /// objects marked `known`. Ids are derived from the scenario name and the object's id, so
    /// a restarted world model gives them the same ids.
    pub fn map_knowledge(&self) -> Vec<WorldObject> {
        let mut out = Vec::new();
        for r in &self.regions {
            let poly: Vec<Vec2> = r
                .polygon
                .get_ref()
                .iter()
                .map(|p| Vec2::new(p[0], p[1]))
                .collect();
            let c = centroid(&poly);
            out.push(self.map_object(
                r.id.get_ref(),
                Category::Region,
                &r.region_type,
                None,
                Pose2::new(c.x, c.y, 0.0),
                Geometry::Polygon(poly),
                None,
            ));
        }
        for w in &self.waypoints {
            out.push(self.map_object(
                w.id.get_ref(),
                Category::Waypoint,
                "waypoint",
                None,
                w.pose.into(),
                Geometry::Point,
                None,
            ));
        }
        for o in self.objects.iter().filter(|o| o.known) {
            let geometry = match &o.size {
                Some(s) => Geometry::Box {
                    length: s.get_ref().x,
                    width: s.get_ref().y,
                },
                None => Geometry::Point,
            };
            let mut obj = self.map_object(
                o.id.get_ref(),
                Category::Object,
                &o.object_type,
                o.subtype.clone(),
                o.pose.into(),
                geometry,
                o.color.clone(),
            );
            obj.label = None;
            out.push(obj);
        }
        out
    }

    #[allow(clippy::too_many_arguments)]
    fn map_object(
        &self,
        id: &str,
        category: Category,
        object_type: &str,
        subtype: Option<String>,
        pose: Pose2,
        geometry: Geometry,
        color: Option<String>,
    ) -> WorldObject {
        let uuid = Uuid::new_v5(
            &Uuid::NAMESPACE_URL,
            format!("fleet-map:{}:{id}", self.name).as_bytes(),
        );
        let mut object = WorldObject::new(uuid, category, object_type, pose, Source::Map);
        object.subtype = subtype;
        object.label = Some(id.to_string());
        object.geometry = geometry;
        object.color = color;
        object
    }
}

fn centroid(poly: &[Vec2]) -> Vec2 {
    let n = poly.len().max(1) as f64;
    let (sx, sy) = poly.iter().fold((0.0, 0.0), |(x, y), p| (x + p.x, y + p.y));
    Vec2::new(sx / n, sy / n)
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = r#"
name = "t"
[[robot]]
name = "husky"
platform = "husky"
pose = { x = 0.0, y = 0.0, yaw = 0.0 }
[[object]]
id = "cone-1"
type = "cone"
pose = { x = 6.0, y = 1.5 }
size = { x = 0.4, y = 0.4 }
truth = { full = true }
[[region]]
id = "road-1"
type = "road"
polygon = [[0.0, -2.0], [40.0, -2.0], [40.0, 2.0], [0.0, 2.0]]
[[waypoint]]
id = "alpha"
pose = { x = 10.0, y = -3.0, yaw = 0.0 }
[[person]]
id = "operator"
pose = { x = 2.0, y = 3.0, yaw = 0.0 }
path = [[2.0, 3.0], [12.0, 3.0]]
"#;

    #[test]
    fn the_documented_example_loads() {
        let s = Scenario::parse("t.toml", GOOD).expect("valid");
        assert_eq!(s.robots.len(), 1);
        assert_eq!(s.objects[0].truth.get("full"), Some(&true));
        let map = s.map_knowledge();
        assert_eq!(
            map.len(),
            2,
            "a region and a waypoint; the cone is not known"
        );
        assert_eq!(map, s.map_knowledge(), "map ids are stable");
    }

    #[test]
    fn a_bad_platform_names_line_and_field() {
        let bad = GOOD.replace("platform = \"husky\"", "platform = \"huskyy\"");
        let e = Scenario::parse("t.toml", &bad).expect_err("bad platform");
        assert_eq!(e.line, 5);
        assert_eq!(e.field, "robot[0].platform");
        assert!(e.message.contains("husky-ur5"), "{e}");
    }

    #[test]
    fn a_missing_field_and_a_wrong_type_are_named() {
        let bad = GOOD.replace(
            "pose = { x = 6.0, y = 1.5 }",
            "pose = { x = \"six\", y = 1.5 }",
        );
        let e = Scenario::parse("t.toml", &bad).expect_err("bad type");
        assert_eq!(e.line, 10);
        assert_eq!(e.field, "object[0].pose");
        let bad = GOOD.replace("type = \"cone\"\n", "");
        let e = Scenario::parse("t.toml", &bad).expect_err("missing type");
        assert!(e.message.contains("type"), "{e}");
        assert_eq!((e.line, e.field.as_str()), (7, "object[0]"), "{e}");
    }

    #[test]
    fn semantic_errors_name_the_field() {
        let bad = GOOD.replace("id = \"alpha\"", "id = \"cone-1\"");
        let e = Scenario::parse("t.toml", &bad).expect_err("duplicate id");
        assert_eq!((e.line, e.field.as_str()), (18, "waypoint[0].id"));
        let bad = GOOD.replace(
            "[[0.0, -2.0], [40.0, -2.0], [40.0, 2.0], [0.0, 2.0]]",
            "[[0.0, 0.0], [1.0, 1.0]]",
        );
        let e = Scenario::parse("t.toml", &bad).expect_err("short polygon");
        assert_eq!(e.field, "region[0].polygon");
        let bad = GOOD.replace(
            "pose = { x = 0.0, y = 0.0, yaw = 0.0 }",
            "pose = { x = 6.0, y = 1.5, yaw = 0.0 }",
        );
        let e = Scenario::parse("t.toml", &bad).expect_err("inside the cone");
        assert_eq!(e.field, "robot[0].pose");
        let bad = GOOD.replace("name = \"husky\"", "name = \"my husky\"");
        assert_eq!(
            Scenario::parse("t.toml", &bad).expect_err("space").field,
            "robot[0].name"
        );
        let walker = "\n[[person]]\nid = \"p\"\npose = { x = 9.0, y = 0.0 }\npath = [[9.0, 0.0], [18.0, 0.0]]\nstart = { robot_within = -1.0 }\n";
        let bad = format!("{GOOD}{walker}");
        let e = Scenario::parse("t.toml", &bad).expect_err("negative distance");
        let line = bad
            .lines()
            .position(|l| l.starts_with("start"))
            .expect("line")
            + 1;
        assert_eq!(
            (e.line, e.field.as_str()),
            (line, "person[1].start.robot_within"),
            "{e}"
        );
    }

    #[test]
    fn a_scenario_beyond_its_limits_is_refused_at_the_first_element_too_many() {
        let with_objects = |n: usize| {
            let mut text = String::from("name = \"big\"\n");
            for i in 0..n {
                text.push_str(&format!(
                    "[[object]]\nid = \"o{i}\"\ntype = \"cone\"\npose = {{ x = {}.0, y = 0.0 }}\nknown = true\n",
                    i + 3
                ));
            }
            text
        };
        let at_limit = with_objects(limits::MAX_OBJECTS);
        assert_eq!(
            Scenario::parse("big.toml", &at_limit)
                .expect("at the limit")
                .objects
                .len(),
            limits::MAX_OBJECTS
        );
        let over = with_objects(limits::MAX_OBJECTS + 1);
        let e = Scenario::parse("big.toml", &over).expect_err("one too many");
        assert_eq!(e.field, format!("object[{}]", limits::MAX_OBJECTS));
        assert_eq!(e.line, 3 + 5 * limits::MAX_OBJECTS, "{e}");
        assert!(e.message.contains("at most 5000"), "{e}");
        // The file's size is checked before any parsing.
        let huge = "#".repeat(limits::MAX_BYTES as usize + 1);
        let e = Scenario::parse("huge.toml", &huge).expect_err("too big");
        assert!(e.message.contains("at most"), "{e}");
        // A region's polygon is bounded too.
        let corners: Vec<String> = (0..=limits::MAX_POINTS)
            .map(|i| format!("[{i}.0, {}.0]", i % 2))
            .collect();
        let region = format!(
            "name = \"r\"\n[[region]]\nid = \"road\"\ntype = \"road\"\npolygon = [{}]\n",
            corners.join(", ")
        );
        let e = Scenario::parse("r.toml", &region).expect_err("too many corners");
        assert_eq!((e.field.as_str(), e.line), ("region[0].polygon", 5), "{e}");
    }

    #[test]
    fn a_coordinate_that_is_no_number_is_refused_where_it_is() {
        // TOML spells them nan and inf; each pose, point and polygon is checked.
        for (from, to, field) in [
            (
                "pose = { x = 0.0, y = 0.0, yaw = 0.0 }",
                "pose = { x = nan, y = 0.0, yaw = 0.0 }",
                "robot[0].pose",
            ),
            (
                "pose = { x = 0.0, y = 0.0, yaw = 0.0 }",
                "pose = { x = 0.0, y = 0.0, yaw = inf }",
                "robot[0].pose",
            ),
            (
                "pose = { x = 6.0, y = 1.5 }",
                "pose = { x = 6.0, y = nan }",
                "object[0].pose",
            ),
            (
                "pose = { x = 10.0, y = -3.0, yaw = 0.0 }",
                "pose = { x = -inf, y = -3.0, yaw = 0.0 }",
                "waypoint[0].pose",
            ),
            (
                "pose = { x = 2.0, y = 3.0, yaw = 0.0 }",
                "pose = { x = 2.0, y = nan, yaw = 0.0 }",
                "person[0].pose",
            ),
            (
                "[[2.0, 3.0], [12.0, 3.0]]",
                "[[2.0, 3.0], [nan, 3.0]]",
                "person[0].pose",
            ),
            (
                "[[0.0, -2.0], [40.0, -2.0]",
                "[[0.0, -2.0], [inf, -2.0]",
                "region[0].polygon",
            ),
        ] {
            assert!(GOOD.contains(from), "{from}");
            let bad = GOOD.replacen(from, to, 1);
            let e = Scenario::parse("t.toml", &bad).expect_err(to);
            assert_eq!(e.field, field, "{to}: {e}");
            assert!(e.message.contains("finite"), "{e}");
        }
    }

    #[test]
    fn unknown_fields_are_refused() {
        let bad = GOOD.replace("color", "colour").replace(
            "truth = { full = true }",
            "truth = { full = true }\ncolour = \"red\"",
        );
        let e = Scenario::parse("t.toml", &bad).expect_err("unknown field");
        assert!(e.message.contains("colour"), "{e}");
    }
}
