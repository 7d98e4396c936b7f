//! The viewer page, embedded in the program at build time: one HTML template with the
//! renderer (`viewer.js`) and the skinning worker (`rig.js`) inlined, so that the served
//! page and the one-file export are the same page and draw the same frame for the same
//! URL. Served, it fetches its avatars from the server; exported, it carries one avatar
//! as base64 in the file.

use base64::Engine;

const TEMPLATE: &str = include_str!("../assets/index.html");
const VIEWER: &str = include_str!("../assets/viewer.js");
const RIG: &str = include_str!("../assets/rig.js");

fn fill(title: &str, payload: &str, embedded: bool) -> String {
    TEMPLATE
        .replace("{{TITLE}}", &escape(title))
        .replace("{{PAYLOAD}}", payload)
        .replace("{{RIG}}", RIG)
        .replace("{{EMBEDDED}}", if embedded { "true" } else { "false" })
        .replace("{{VIEWER}}", VIEWER)
}

/// The page `smalpets serve` serves: it asks the server for its avatars.
pub fn served() -> String {
    fill("smalpets viewer", "", false)
}

/// The one-file page of one avatar's `payload` (from [`crate::payload::build`]): opens
/// from disk in any current browser, with no server and no network.
pub fn standalone(payload: &[u8], title: &str) -> String {
    let b64 = base64::engine::general_purpose::STANDARD.encode(payload);
    fill(title, &b64, true)
}

/// Text safe inside HTML.
fn escape(s: &str) -> String {
    s.chars()
        .map(|c| match c {
            '&' => "&amp;".to_string(),
            '<' => "&lt;".to_string(),
            '>' => "&gt;".to_string(),
            '"' => "&quot;".to_string(),
            c => c.to_string(),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_page_inlines_its_scripts_and_the_export_its_avatar() {
        let page = served();
        assert!(!page.contains("{{"), "a placeholder was left in the page");
        assert!(page.contains("SMALPETS_EMBEDDED = false"));
        assert!(page.contains("function faceFrames"));
        let one = standalone(b"SPV1abcd", "<my dog>");
        assert!(one.contains("<title>&lt;my dog&gt;</title>"));
        assert!(
            one.contains("U1BWMWFiY2Q="),
            "the payload is not in the page as base64"
        );
        assert!(one.contains("SMALPETS_EMBEDDED = true"));
        // Nothing reaches outside the file.
        for needle in ["http://", "https://", "src=\"", "href=\"http"] {
            assert!(
                !one.contains(needle),
                "the page refers outside itself: {needle}"
            );
        }
    }
}
