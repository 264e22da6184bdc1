//! Any text a browser may send over the console's WebSocket, as the console parses it:
//! a request or a refusal, never a panic; whatever is accepted is bounded (names are names,
//! utterances and passwords within their caps), and a refusal never echoes much of it.
#![no_main]

use libfuzzer_sys::fuzz_target;
use operator_hub::web::request::{MAX_PASSWORD_BYTES, MAX_REFUSAL_BYTES, Request};
use schemas::keys::valid_name;
use schemas::operator::MAX_UTTERANCE_BYTES;

fuzz_target!(|bytes: &[u8]| {
    let Ok(text) = std::str::from_utf8(bytes) else {
        return;
    };
    match Request::parse(text) {
        Ok(Request::SignIn { operator, password }) => {
            assert!(valid_name(&operator));
            assert!(password.len() <= MAX_PASSWORD_BYTES);
        }
        Ok(Request::Say { robot, text }) => {
            assert!(robot.is_none_or(|r| valid_name(&r)));
            assert!(!text.is_empty() && text.len() <= MAX_UTTERANCE_BYTES);
        }
        Ok(Request::Stop { robot }) => assert!(valid_name(&robot)),
        Ok(Request::StopAll) => {}
        Err(e) => {
            // What the page is told names at most a name's worth of what it sent, escaped
            // (plus the JSON parser's own short message).
            assert!(e.to_string().len() <= MAX_REFUSAL_BYTES, "{e}");
        }
    }
});
