//! The context catalogue: the contexts C = {c_1 … c_k} CLIP tells apart, the
//! behaviour phrase b_i of each, and the prompt texts around them.

use serde::{Deserialize, Serialize};

use super::validate::{Checker, Problem};

/// One context and its behaviour.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct Context {
    /// Short identifier (logs, topics, recordings), e.g. `corridor`.
    pub name: String,
    /// c_i as CLIP reads it: "This is a picture of {description}".
    pub description: String,
    /// b_i: fills the blank of "… such that the robot ___".
    pub behaviour: String,
    /// Optional override of the number of marker rows l in this context.
    pub rows: Option<usize>,
    /// Whether the answer check (`reference.check_answers`) asks CLIP's
    /// paved check about every answered marker in this context (where the
    /// behaviour is to stay on pavement; default false).
    pub check_paved: bool,
}

/// A whole catalogue file.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct Catalogue {
    /// The contexts, in order.
    pub context: Vec<Context>,
    /// `[prompt]`: the texts around the behaviour phrase sent to the large VLM.
    pub prompt: PromptSection,
}

impl Catalogue {
    /// The context named `name`.
    pub fn get(&self, name: &str) -> Option<&Context> {
        self.context.iter().find(|c| c.name == name)
    }
}

/// The placeholder in [`PromptSection::template`] that the behaviour phrase replaces.
pub const BEHAVIOUR_PLACEHOLDER: &str = "{behaviour}";
/// The placeholder, allowed in every prompt text, that the number of markers N replaces.
pub const MARKERS_PLACEHOLDER: &str = "{markers}";

/// `[prompt]`: the prompt texts of section IV-A and the "no CbP" ablation.
///
/// The prompt sent with context-based prompting (CbP) is
/// `template` (with `{behaviour}` filled) + `new_task` + `answer_format`;
/// without CbP it is `no_cbp` + `new_task` + `answer_format`. Every text may
/// use `{markers}` for the number of markers on the image.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct PromptSection {
    /// The behavioural prompt T_b; must contain `{behaviour}` exactly once.
    pub template: String,
    /// Tells the model to treat the query as a new task (against the
    /// repeating-pattern hallucination of section V-E).
    pub new_task: String,
    /// The exact form the answer must take.
    pub answer_format: String,
    /// The one detailed prompt covering every context, for the "no CbP" ablation.
    pub no_cbp: String,
}

impl Default for PromptSection {
    fn default() -> Self {
        Self {
            template: "You are navigating a robot in this scenario. The numbers marked in the \
                       image denote regions where you can navigate the robot. Pick a list of \
                       numbers marked in the image such that the robot {behaviour}."
                .into(),
            new_task: "Consider this query a new task: disregard all earlier inputs and \
                       outputs, and answer only from this image and this text."
                .into(),
            answer_format: "Answer with only a JSON list of the chosen numbers, in the order \
                            the robot should visit them, for example [2, 5, 8], using only \
                            numbers from 1 to {markers} that are marked in the image."
                .into(),
            no_cbp: "You are navigating a robot in this scenario. The numbers marked in the \
                     image denote regions where you can navigate the robot. Pick a list of \
                     numbers marked in the image such that the robot behaves as a polite \
                     person would: in an indoor corridor it stays close to the right wall; \
                     near people it does not pass between people standing together in a \
                     group and keeps a polite distance from everyone; outdoors it stays on \
                     the paved sidewalk and avoids grass, gravel and the road; at a street \
                     it crosses only on the crosswalk; at a detour sign it goes around the \
                     sign in the direction its arrow points."
                .into(),
        }
    }
}

/// Every problem with the values of a catalogue.
pub fn validate_catalogue(c: &Catalogue) -> Vec<Problem> {
    let mut k = Checker::default();
    k.count("context", c.context.len(), 1, 64);
    for (i, ctx) in c.context.iter().enumerate() {
        let key = |f: &str| format!("context[{i}].{f}");
        k.non_empty(&key("name"), &ctx.name);
        k.non_empty(&key("description"), &ctx.description);
        k.non_empty(&key("behaviour"), &ctx.behaviour);
        if let Some(rows) = ctx.rows {
            k.count(&key("rows"), rows, 1, 10);
        }
        if c.context[..i].iter().any(|o| o.name == ctx.name) {
            k.problem(
                key("name"),
                format!("\"{}\" is used by an earlier context", ctx.name),
            );
        }
    }
    validate_prompt(&mut k, &c.prompt);
    k.problems
}

/// Longest prompt text accepted, in bytes (a detailed no-CbP prompt fits many times over).
const MAX_PROMPT_TEXT: usize = 8192;

fn validate_prompt(k: &mut Checker, p: &PromptSection) {
    let texts = [
        ("prompt.template", &p.template),
        ("prompt.new_task", &p.new_task),
        ("prompt.answer_format", &p.answer_format),
        ("prompt.no_cbp", &p.no_cbp),
    ];
    for (key, text) in texts {
        k.non_empty(key, text);
        if text.len() > MAX_PROMPT_TEXT {
            k.problem(
                key,
                format!(
                    "is {} bytes long: at most {MAX_PROMPT_TEXT} allowed",
                    text.len()
                ),
            );
        }
        let allowed: &[&str] = if key == "prompt.template" {
            &[BEHAVIOUR_PLACEHOLDER, MARKERS_PLACEHOLDER]
        } else {
            &[MARKERS_PLACEHOLDER]
        };
        for found in placeholders(text) {
            if !allowed.contains(&found) {
                k.problem(
                    key,
                    format!(
                        "unknown placeholder {found}: allowed here {}",
                        allowed.join(", ")
                    ),
                );
            }
        }
    }
    let n = p.template.matches(BEHAVIOUR_PLACEHOLDER).count();
    if n != 1 && !p.template.trim().is_empty() {
        k.problem(
            "prompt.template",
            format!(
                "contains {BEHAVIOUR_PLACEHOLDER} {n} times: it must appear exactly once, \
                 where the context's behaviour phrase goes"
            ),
        );
    }
}

/// The `{identifier}` placeholders in `text`, in order (other braces are plain text).
fn placeholders(text: &str) -> impl Iterator<Item = &str> {
    text.match_indices('{').filter_map(move |(start, _)| {
        let rest = &text[start + 1..];
        let end = rest.find('}')?;
        let name = &rest[..end];
        let is_ident = !name.is_empty()
            && name
                .chars()
                .all(|ch| ch.is_ascii_alphanumeric() || ch == '_');
        is_ident.then(|| &text[start..start + end + 2])
    })
}
