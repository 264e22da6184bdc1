//! Any string as a fleet, robot or operator name, and any key as the fleet parses names back
//! out of it: a name is accepted only if it is 1–64 bytes of ASCII letters, digits, `-`, `_`;
//! an accepted name goes into every key and comes back out the same; a key that names no one
//! (a wildcard, another fleet, a chunk that cannot be a name) gives no name.
#![no_main]

use libfuzzer_sys::fuzz_target;
use schemas::keys::{Keys, MAX_NAME_BYTES, check_name, valid_name};

fuzz_target!(|bytes: &[u8]| {
    let Ok(text) = std::str::from_utf8(bytes) else {
        return;
    };
    let documented = !text.is_empty()
        && text.len() <= MAX_NAME_BYTES
        && text
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'-' || b == b'_');
    assert_eq!(check_name(text).is_ok(), documented, "{text:?}");
    assert_eq!(valid_name(text), documented);
    let keys = Keys::new("f");
    if documented {
        assert_eq!(keys.operator_from_key(&keys.operator_said(text)), Some(text));
        assert_eq!(keys.operator_from_say_key(&keys.hub_say(text)), Some(text));
        assert_eq!(keys.robot_from_key(&keys.robot_state(text)), Some(text));
        assert_eq!(keys.robot_from_alive(&keys.alive("robot", text)), Some(text));
        assert_eq!(keys.robot_from_world_edit(&keys.world_edit_by(text)), Some(text));
    }
    // Whatever the key, a name parsed out of it is a valid name.
    for name in [
        keys.operator_from_key(text),
        keys.operator_from_say_key(text),
        keys.robot_from_key(text),
        keys.robot_from_alive(text),
        keys.robot_from_world_edit(text),
    ]
    .into_iter()
    .flatten()
    {
        assert!(valid_name(name), "{name:?} from {text:?}");
    }
});
