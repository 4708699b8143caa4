//! The reference task's side of the answer check
//! ([`convoi_core::answer_check`], `reference.check_answers`): CLIP's paved
//! verdict on every marker of a query (in contexts whose catalogue entry says
//! `check_paved`), the direction of the path being followed, and the re-ask
//! of a failed answer — the same image, marked again without the failing
//! markers.

use super::perception::Perception;
use super::reference_task::QueryRequest;
use convoi_core::answer_check::FailedMarker;
use convoi_core::frames::wrap_angle;
use convoi_core::marking::{LabelStyle, MarkerTable, draw_markers, encode_jpeg};
use convoi_core::policy::QueryReason;
use convoi_core::reference::ReferencePath;
use convoi_core::time::Stamp;
use image::RgbImage;
use std::sync::Arc;

/// CLIP's paved verdict on the patch (`patch` pixels a side) around every
/// marker of `table` on `image`, in the table's order.
pub(super) fn paved_verdicts(
    perception: &mut dyn Perception,
    image: &RgbImage,
    table: &MarkerTable,
    patch: u32,
) -> Vec<Option<bool>> {
    table
        .markers
        .iter()
        .map(|m| perception.is_paved(image, m.pixel, patch))
        .collect()
}

/// The direction of `path` (the one being followed) in the robot frame at
/// `capture`, when it was chosen for `context`: what the first leg of a new
/// answer must not turn back on.
pub(super) fn previous_heading(
    path: Option<&ReferencePath>,
    context: &str,
    capture: convoi_core::frames::Pose2,
) -> Option<f64> {
    let path = path.filter(|p| p.context == context)?;
    path.heading().map(|h| wrap_angle(h - capture.yaw))
}

/// The re-ask of `query` whose answer failed with `failed`: its image marked
/// again without the failing markers and those CLIP called unpaved (the
/// others renumbered), with `prompt`
/// for the new count, as query `id`. `None` when no marker would be left.
pub(super) fn reask(
    query: &QueryRequest,
    failed: &[FailedMarker],
    id: u64,
    prompt: impl FnOnce(u32) -> Result<String, String>,
    style: &LabelStyle,
) -> Result<QueryRequest, String> {
    // The failing markers, and every other one CLIP called unpaved: the
    // re-ask offers only what passed.
    let numbers: Vec<u32> = failed
        .iter()
        .map(|f| f.number)
        .chain(
            query
                .table
                .markers
                .iter()
                .zip(query.paved.iter())
                .filter(|(_, p)| **p == Some(false))
                .map(|(m, _)| m.number),
        )
        .collect();
    let (table, kept) = query.table.without(&numbers);
    if table.is_empty() {
        return Err("every marker failed the answer check: nothing left to ask about".into());
    }
    let paved: Vec<Option<bool>> = kept
        .iter()
        .map(|&i| query.paved.get(i).copied().flatten())
        .collect();
    let count = u32::try_from(table.len()).unwrap_or(u32::MAX);
    let prompt = prompt(count)?;
    let marked = draw_markers(&query.image, &table, style);
    let jpeg = encode_jpeg(&marked, 85).map_err(|e| e.to_string())?;
    Ok(QueryRequest {
        id,
        reason: QueryReason::AnswerRejected,
        jpeg: Arc::new(jpeg),
        marked: Arc::new(marked),
        table: Arc::new(table),
        context: query.context.clone(),
        behaviour: query.behaviour.clone(),
        prompt,
        capture_pose: query.capture_pose,
        sent_at: Stamp::ZERO,
        image: Arc::clone(&query.image),
        paved: Arc::new(paved),
        reask_of: Some(query.id),
    })
}

/// The failures of an answer in words: "marker 6: its patch is not paved; …".
pub(super) fn describe(failed: &[FailedMarker]) -> String {
    failed
        .iter()
        .map(|f| format!("marker {}: {}", f.number, f.failure.describe()))
        .collect::<Vec<_>>()
        .join("; ")
}
