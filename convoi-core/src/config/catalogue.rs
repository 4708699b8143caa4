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
}

/// A whole catalogue file.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct Catalogue {
    /// The contexts, in order.
    pub context: Vec<Context>,
}

impl Catalogue {
    /// The context named `name`.
    pub fn get(&self, name: &str) -> Option<&Context> {
        self.context.iter().find(|c| c.name == name)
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
    k.problems
}
