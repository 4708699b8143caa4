//! The prompts built from the shipped catalogue, `config/contexts/default.toml`.

use convoi_core::config::{PromptSection, parse_catalogue};
use convoi_vlm::prompt::prompt_for;

fn shipped() -> convoi_core::config::Catalogue {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../config/contexts/default.toml"
    );
    let text = std::fs::read_to_string(path).expect("read the shipped catalogue");
    parse_catalogue(&text).expect("the shipped catalogue is valid")
}

#[test]
fn every_context_gets_the_papers_prompt() {
    let cat = shipped();
    for ctx in &cat.context {
        let p = prompt_for(&cat, Some(&ctx.name), false, 12).expect("prompt");
        let behaviour = ctx.behaviour.trim_end_matches('.');
        assert!(
            p.starts_with("You are navigating a robot in this scenario. The numbers marked in the image denote regions where you can navigate the robot. Pick a list of numbers marked in the image such that the robot "),
            "{p}"
        );
        assert!(
            p.contains(&format!("such that the robot {behaviour}.")),
            "{p}"
        );
        assert!(
            p.contains("new task") && p.contains("disregard all earlier inputs and outputs"),
            "{p}"
        );
        assert!(p.contains("JSON list") && p.contains("from 1 to 12"), "{p}");
        assert!(
            !p.contains('{') && !p.contains('}'),
            "a placeholder is left: {p}"
        );
    }
    let no_cbp = prompt_for(&cat, None, true, 12).expect("no-CbP prompt");
    for word in ["right wall", "group", "sidewalk", "crosswalk", "detour"] {
        assert!(
            no_cbp.contains(word),
            "the no-CbP prompt lacks {word:?}: {no_cbp}"
        );
    }
}

#[test]
fn the_shipped_texts_are_the_built_in_defaults() {
    // Keep the two in step: a catalogue without [prompt] behaves like the shipped one.
    assert_eq!(shipped().prompt, PromptSection::default());
}
