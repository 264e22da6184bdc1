//! A scenario's world as grounding sees it, with ground-truth poses: for the `ground` command
//! and evaluations, where ids must be the scenario's own.

use std::collections::{BTreeMap, HashMap};

use scenario::Scenario;
use schemas::common::{Capability, Pose2};
use schemas::world::{Belief, Category, Geometry, Source, WorldObject, WorldSnapshot};
use uuid::Uuid;

pub struct ScenarioWorld {
    pub snapshot: WorldSnapshot,
    /// Scenario id of every object, by its uuid in the snapshot.
    ids: HashMap<Uuid, String>,
    /// Robots: name, pose, capabilities.
    pub robots: Vec<(String, Pose2, Vec<Capability>)>,
}

fn uuid_for(scenario: &str, id: &str) -> Uuid {
    Uuid::new_v5(
        &Uuid::NAMESPACE_URL,
        format!("fleet-map:{scenario}:{id}").as_bytes(),
    )
}

impl ScenarioWorld {
    pub fn new(s: &Scenario) -> Self {
        let mut objects = s.map_knowledge();
        for o in s.objects.iter().filter(|o| !o.known) {
            let mut properties = BTreeMap::new();
            for (k, v) in &o.truth {
                // Known to the speaker as the simulator knows it: a firm belief.
                properties.insert(
                    k.clone(),
                    if *v {
                        Belief::new(9.0, 1.0)
                    } else {
                        Belief::new(1.0, 9.0)
                    },
                );
            }
            let mut object = WorldObject::new(
                uuid_for(&s.name, o.id.get_ref()),
                Category::Object,
                o.object_type.clone(),
                o.pose.into(),
                Source::Map,
            );
            object.subtype = o.subtype.clone();
            object.geometry = match &o.size {
                Some(sz) => Geometry::Box {
                    length: sz.get_ref().x,
                    width: sz.get_ref().y,
                },
                None => Geometry::Point,
            };
            object.color = o.color.clone();
            object.properties = properties;
            object.observations = 1;
            objects.push(object);
        }
        for p in &s.people {
            let mut person = WorldObject::new(
                uuid_for(&s.name, p.id.get_ref()),
                Category::Person,
                "person",
                p.pose.into(),
                Source::Map,
            );
            person.label = Some(p.id.get_ref().clone());
            person.observations = 1;
            objects.push(person);
        }
        let mut ids = HashMap::new();
        for (id, uuid) in s
            .objects
            .iter()
            .map(|o| o.id.get_ref())
            .chain(s.regions.iter().map(|r| r.id.get_ref()))
            .chain(s.waypoints.iter().map(|w| w.id.get_ref()))
            .chain(s.people.iter().map(|p| p.id.get_ref()))
            .map(|id| (id.clone(), uuid_for(&s.name, id)))
        {
            ids.insert(uuid, id);
        }
        let robots = s
            .robots
            .iter()
            .map(|r| {
                let platform = schemas::common::Platform::from(r.platform);
                (
                    r.name.get_ref().clone(),
                    Pose2::from(*r.pose.get_ref()),
                    platform.capabilities().to_vec(),
                )
            })
            .collect();
        Self {
            snapshot: WorldSnapshot {
                revision: 1,
                objects,
            },
            ids,
            robots,
        }
    }

    /// Takes declared facts into the world as the world model weighs an operator's word:
    /// four observations' worth on the side they declare (its `Trust` of operators).
    pub fn declare(&mut self, facts: &[schemas::grounding::DeclaredFact]) {
        for f in facts {
            let schemas::grounding::FactSubject::Object(id) = f.subject else {
                continue;
            };
            let holds = match f.value.as_str() {
                "true" => true,
                "false" => false,
                _ => continue,
            };
            if let Some(o) = self.snapshot.objects.iter_mut().find(|o| o.id == id) {
                let belief = o
                    .properties
                    .entry(f.property.clone())
                    .or_insert_with(|| Belief::new(1.0, 1.0));
                if holds {
                    belief.alpha += 4.0;
                } else {
                    belief.beta += 4.0;
                }
            }
        }
        self.snapshot.revision += 1;
    }

    /// The scenario id of a snapshot object.
    pub fn id(&self, uuid: Uuid) -> String {
        self.ids
            .get(&uuid)
            .cloned()
            .unwrap_or_else(|| uuid.to_string())
    }
}
