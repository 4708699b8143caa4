//! The text prompt T_b of section IV-A, built from the catalogue's `[prompt]` texts.
//!
//! With context-based prompting (CbP) the prompt is the template with the
//! context's behaviour phrase in the blank, then the "new task" phrase
//! (against the repeating-pattern hallucination of section V-E), then the
//! answer format. The "no CbP" ablation puts the one detailed prompt of the
//! catalogue in place of the template.

use convoi_core::config::{
    BEHAVIOUR_PLACEHOLDER, Catalogue, Context, MARKERS_PLACEHOLDER, PromptSection,
};
use thiserror::Error;

/// Which prompt to build.
#[derive(Debug, Clone, Copy)]
pub enum PromptMode<'a> {
    /// Context-based prompting: the behaviour of this context fills the template.
    Context(&'a Context),
    /// The "no CbP" ablation: one detailed prompt for every context.
    NoCbp,
}

/// The context asked for is not in the catalogue.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("context \"{name}\" is not in the catalogue; it has: {known}")]
pub struct UnknownContext {
    /// The name asked for.
    pub name: String,
    /// The catalogue's context names, comma-separated.
    pub known: String,
}

/// The prompt for an image with `markers` numbers on it.
pub fn build_prompt(texts: &PromptSection, mode: PromptMode<'_>, markers: u32) -> String {
    let head = match mode {
        PromptMode::Context(ctx) => {
            let behaviour = ctx.behaviour.trim().trim_end_matches('.').trim_end();
            texts.template.replace(BEHAVIOUR_PLACEHOLDER, behaviour)
        }
        PromptMode::NoCbp => texts.no_cbp.clone(),
    };
    [
        head.trim(),
        texts.new_task.trim(),
        texts.answer_format.trim(),
    ]
    .into_iter()
    .filter(|s| !s.is_empty())
    .collect::<Vec<_>>()
    .join("\n")
    .replace(MARKERS_PLACEHOLDER, &markers.to_string())
}

/// The prompt for context `name` of `catalogue` (ignored when `no_cbp`).
pub fn prompt_for(
    catalogue: &Catalogue,
    name: Option<&str>,
    no_cbp: bool,
    markers: u32,
) -> Result<String, UnknownContext> {
    if no_cbp {
        return Ok(build_prompt(&catalogue.prompt, PromptMode::NoCbp, markers));
    }
    let name = name.unwrap_or_default();
    match catalogue.get(name) {
        Some(ctx) => Ok(build_prompt(
            &catalogue.prompt,
            PromptMode::Context(ctx),
            markers,
        )),
        None => Err(UnknownContext {
            name: name.to_string(),
            known: catalogue
                .context
                .iter()
                .map(|c| c.name.as_str())
                .collect::<Vec<_>>()
                .join(", "),
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn corridor() -> Context {
        Context {
            name: "corridor".into(),
            description: "an indoor corridor".into(),
            behaviour: "stays close to the right wall of the corridor.".into(),
            rows: None,
            check_paved: false,
        }
    }

    #[test]
    fn context_prompt_is_the_papers_template_with_the_behaviour() {
        let p = build_prompt(
            &PromptSection::default(),
            PromptMode::Context(&corridor()),
            18,
        );
        assert!(
            p.starts_with(
                "You are navigating a robot in this scenario. The numbers marked in the image \
                 denote regions where you can navigate the robot. Pick a list of numbers marked \
                 in the image such that the robot stays close to the right wall of the corridor.\n"
            ),
            "{p}"
        );
        assert!(p.contains("new task"), "{p}");
        assert!(
            p.contains("disregard all earlier inputs and outputs"),
            "{p}"
        );
        assert!(p.contains("from 1 to 18"), "{p}");
        assert!(!p.contains('{'), "{p}");
    }

    #[test]
    fn no_cbp_prompt_covers_every_context() {
        let cat = Catalogue {
            context: vec![corridor()],
            prompt: PromptSection::default(),
        };
        let p = prompt_for(&cat, None, true, 12).unwrap();
        assert!(p.contains("right wall") && p.contains("crosswalk"), "{p}");
        assert!(p.contains("from 1 to 12"), "{p}");
        let err = prompt_for(&cat, Some("beach"), false, 12).unwrap_err();
        assert_eq!(
            err.to_string(),
            "context \"beach\" is not in the catalogue; it has: corridor"
        );
    }
}
