//! The reference task (sections IV-D, IV-E): decides when to ask the large
//! VLM, marks the image for it, turns answers into reference paths in the odom
//! frame, and extrapolates while the context holds.
//!
//! It is a synchronous state machine on the pipeline clock ([`Stamp`]):
//! [`ReferenceTask::tick`] may hand back a [`QueryRequest`], and the
//! [`driver`](super::driver) that runs it — the same on the robot, in the
//! simulator and in a replay — asks an [`Answerer`](super::answerer::Answerer)
//! and delivers the result later with [`ReferenceTask::on_answer`].

pub use super::answerer::{Answer, AnswerError};
pub use super::decisions::{AnswerSource, DecisionRecord, Reply};
pub use super::perception::{ContextEstimate, Perception, UNKNOWN_CONTEXT};
use super::slots::InputSlots;
use convoi_core::camera::GroundHomography;
use convoi_core::config::{Catalogue, PlatformConfig};
use convoi_core::frames::Pose2;
use convoi_core::grid::{GridBuilder, LocalMap};
use convoi_core::marking::{LabelStyle, MarkerTable, MarkingParams, encode_jpeg, mark};
use convoi_core::policy::{Decision, PolicyInput, QueryReason, decide};
use convoi_core::reference::ReferencePath;
use convoi_core::time::Stamp;
use convoi_vlm::prompt::prompt_for;
use image::RgbImage;
use nalgebra::Point2;
use std::sync::Arc;

/// Seconds an image may be newer than the newest odometry and still take its
/// pose (odometry at 20 Hz or faster arrives within this).
const CAPTURE_POSE_TOLERANCE: f64 = 0.1;

/// Metres odometry may move beyond what the robot can drive between two
/// ticks before it counts as a jump: the control step's rule, which stops the robot.
const ODOMETRY_JUMP_SLACK: f64 = convoi_core::odometry::JUMP_SLACK;

/// A query for the large VLM: the marked image, its table and the context.
#[derive(Debug, Clone)]
pub struct QueryRequest {
    /// Identifies the answer that belongs to it.
    pub id: u64,
    /// Why it was sent.
    pub reason: QueryReason,
    /// I^Mark_t as JPEG.
    pub jpeg: Arc<Vec<u8>>,
    /// I^Mark_t as an image (for recording).
    pub marked: Arc<RgbImage>,
    /// Number → point: how the answer becomes a path.
    pub table: Arc<MarkerTable>,
    /// The context the behaviour prompt is for.
    pub context: String,
    /// Its behaviour phrase.
    pub behaviour: String,
    /// The prompt to send with the image (the context's behaviour prompt,
    /// or the generic one without CbP).
    pub prompt: String,
    /// The robot's odom pose at image capture.
    pub capture_pose: Pose2,
    /// When it was sent (pipeline clock).
    pub sent_at: Stamp,
    /// The camera image as captured, unmarked (a re-ask marks it again).
    pub image: Arc<RgbImage>,
    /// CLIP's paved verdict per marker of `table` (empty when the answer
    /// check does not ask in this context).
    pub paved: Arc<Vec<Option<bool>>>,
    /// The query whose answer failed the answer check, when this re-asks it.
    pub reask_of: Option<u64>,
}

/// Switches of the method (the paper's ablations and our predictive querying).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TaskOptions {
    /// Multi-modal visual marking (false: the "no MMVM" ablation).
    pub mmvm: bool,
    /// Extrapolate while the context holds (false: query every time the path runs out).
    pub extrapolate: bool,
    /// Seconds before a failed query is retried.
    pub retry_after: f64,
    /// Seconds without `stuck_distance` of progress after which the path is
    /// dropped and a new one asked for (0 disables).
    pub stuck_after: f64,
    /// Metres the robot must cover in `stuck_after` seconds.
    pub stuck_distance: f64,
    /// An image older than this (by its stamp) is not marked, seconds.
    pub image_max_age: f64,
    /// Ask every query with the generic prompt (the "no CbP" ablation).
    pub no_cbp: bool,
}

impl Default for TaskOptions {
    fn default() -> Self {
        Self {
            mmvm: true,
            extrapolate: true,
            retry_after: 1.0,
            stuck_after: 6.0,
            stuck_distance: 0.25,
            image_max_age: 1.0,
            no_cbp: false,
        }
    }
}

/// Why a path was not extrapolated, and whether coming closer can change it.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Refusal {
    /// The reason, as the decision stream says it.
    why: &'static str,
    /// The new point is not yet in view or not yet seen by the scan: from
    /// nearer, the same point may pass.
    lifts_closer: bool,
}

impl Refusal {
    /// A refusal that holds wherever the robot is (the line leads away, an
    /// obstacle, unpaved ground, enough points already).
    fn firm(why: &'static str) -> Self {
        Self {
            why,
            lifts_closer: false,
        }
    }

    /// A refusal that may lift as the robot comes closer.
    fn until_closer(why: &'static str) -> Self {
        Self {
            why,
            lifts_closer: true,
        }
    }
}

/// The reference task's state.
pub struct ReferenceTask {
    platform: PlatformConfig,
    catalogue: Catalogue,
    homography: GroundHomography,
    options: TaskOptions,
    builder: GridBuilder,
    map: LocalMap,
    style: LabelStyle,
    path: Option<ReferencePath>,
    next_id: u64,
    retry_at: Stamp,
    expected_latency: f64,
    records: Vec<DecisionRecord>,
    /// Where the robot was, and when, at the start of the current progress window.
    progress_mark: Option<(Stamp, Pose2)>,
    /// The context of the previous tick.
    last_context: Option<String>,
    /// The odometry pose and time of the previous tick (to see it jump).
    last_pose: Option<(Stamp, Pose2)>,
    /// Since when the path has lain behind the robot
    /// ([`ReferencePath::lies_behind`]), without a break.
    behind_since: Option<Stamp>,
    /// Why there is no path (for the status): no answer yet, the last
    /// failure, or why the last one was dropped.
    why_no_path: String,
    /// The re-ask of an answer that failed the answer check, sent at the next tick.
    reask: Option<QueryRequest>,
}

/// What the status says while there is no path and nothing went wrong.
const NO_ANSWER_YET: &str = "no answer yet";

impl ReferenceTask {
    /// A task for `platform`, with `catalogue`'s behaviours. Fails when the
    /// camera gives no usable homography.
    pub fn new(
        platform: &PlatformConfig,
        catalogue: &Catalogue,
        options: TaskOptions,
    ) -> Result<Self, convoi_core::camera::HomographyError> {
        let builder = GridBuilder::new(platform.grid_options());
        let map = builder.new_map();
        Ok(Self {
            homography: platform.camera.homography()?,
            platform: platform.clone(),
            catalogue: catalogue.clone(),
            options,
            builder,
            map,
            style: LabelStyle::default(),
            path: None,
            next_id: 1,
            retry_at: Stamp(i64::MIN),
            expected_latency: platform.reference.t_query,
            records: Vec::new(),
            progress_mark: None,
            last_context: None,
            last_pose: None,
            behind_since: None,
            why_no_path: NO_ANSWER_YET.into(),
            reask: None,
        })
    }

    /// The decision stream so far (since the last [`take_records`](Self::take_records)).
    pub fn records(&self) -> &[DecisionRecord] {
        &self.records
    }

    /// Hands over the decision stream so far and starts a new one (a
    /// daemon that runs for days publishes its records and lets them go).
    pub fn take_records(&mut self) -> Vec<DecisionRecord> {
        std::mem::take(&mut self.records)
    }

    /// The current reference path.
    pub fn path(&self) -> Option<&ReferencePath> {
        self.path.as_ref()
    }

    /// Why the robot is not following a reference path, `None` while it is
    /// (there is a path, and it does not lie behind the robot): for the
    /// status.
    pub fn not_following(&self) -> Option<&str> {
        match (&self.path, self.behind_since) {
            (Some(_), None) => None,
            (Some(_), Some(_)) => Some("the path lies behind the robot"),
            (None, _) => Some(&self.why_no_path),
        }
    }

    /// One decision at time `now` from the newest inputs, with a query
    /// still waiting for its answer or not (`query_in_flight`: the driver
    /// holds it). Returns a query to send, if one is due; its answer goes to
    /// [`on_answer`](Self::on_answer).
    pub fn tick(
        &mut self,
        now: Stamp,
        slots: &InputSlots,
        perception: &mut dyn Perception,
        query_in_flight: bool,
    ) -> Option<QueryRequest> {
        if !query_in_flight && let Some(mut reask) = self.reask.take() {
            reask.sent_at = now;
            self.record_query(now, &reask);
            return Some(reask);
        }
        let odom = slots.odom.load_full()?;
        let pose = odom.value.pose;
        self.drop_path_if_odometry_jumped(now, pose, slots);
        let image = slots.image.load_full()?;
        let scan = slots.scan.load_full()?;
        // Only what is recent (and not from the future) is marked, and the
        // capture pose is the odometry at the image's stamp, not the newest.
        if !image.stamp.is_fresh_at(now, self.options.image_max_age)
            || !scan
                .stamp
                .is_fresh_at(now, self.platform.planner.stale_after)
        {
            return None;
        }
        let capture = slots.pose_at(image.stamp, CAPTURE_POSE_TOLERANCE).ok()?;
        let estimate = perception.context(&image.value);
        let context = estimate
            .as_ref()
            .map(|c| c.name.clone())
            .unwrap_or_else(|| UNKNOWN_CONTEXT.into());
        if self.last_context.as_deref() != Some(context.as_str()) {
            self.records.push(DecisionRecord::Context {
                t: now.as_secs_f64(),
                name: context.clone(),
                probabilities: estimate.map(|c| c.probabilities).unwrap_or_default(),
            });
            self.last_context = Some(context.clone());
        }
        if self.stuck(now, pose) && !query_in_flight && now >= self.retry_at {
            self.drop_path(
                now,
                slots,
                "no progress: path dropped",
                "no progress: asking again",
            );
            return self.start_query(
                now,
                QueryReason::Stuck,
                capture,
                &scan.value,
                &image.value,
                context,
                perception,
            );
        }
        let last = self.path.as_ref().and_then(|p| p.last_point_distance(pose));
        // A path whose end is within d_row of the goal already leads there
        // (with a follow_path route, the goal is the route's stretch ahead).
        let goal =
            super::goals::query_goal(slots, (pose.x, pose.y), self.platform.reference.d_thresh);
        let path_reaches_goal = match (self.path.as_ref().and_then(|p| p.points.last()), goal) {
            (Some(&(x, y)), Some((gx, gy))) => {
                (x - gx).hypot(y - gy) < self.platform.marking.row_spacing
            }
            _ => false,
        };
        // A path behind the robot is of no use however far its end (the
        // planner follows only points ahead); one that reaches the goal is
        // done with once the robot is past its end.
        let behind = !path_reaches_goal
            && self
                .path
                .as_ref()
                .is_some_and(|p| p.lies_behind(pose, goal));
        self.behind_since = if behind {
            self.behind_since.or(Some(now))
        } else {
            None
        };
        let lead = if self.platform.reference.predictive {
            odom.value.v.max(0.0) * self.expected_latency
        } else {
            0.0
        };
        let decision = decide(&PolicyInput {
            has_path: self.path.is_some(),
            same_context: self.path.as_ref().is_some_and(|p| p.context == context),
            path_behind: self.behind_since.is_some_and(|t0| {
                now.0.saturating_sub(t0.0) >= ns(self.platform.reference.behind_after)
            }),
            last_point_distance: last.unwrap_or(0.0),
            d_thresh: self.platform.reference.d_thresh,
            lead,
            query_in_flight,
            retry_due: now >= self.retry_at,
        });
        let reason = match decision {
            Decision::Wait | Decision::Keep => return None,
            Decision::Extrapolate { .. } if path_reaches_goal => return None,
            Decision::Query(QueryReason::PathBehind) => {
                self.drop_path(
                    now,
                    slots,
                    "the path lies behind the robot: path dropped",
                    "the path lay behind the robot: asking again",
                );
                QueryReason::PathBehind
            }
            Decision::Query(reason) => reason,
            Decision::Extrapolate { .. } if !self.options.extrapolate => {
                QueryReason::ExtrapolationFailed
            }
            Decision::Extrapolate { early } => {
                match self.try_extrapolate(now, pose, goal, &scan.value, &image.value, perception) {
                    Ok(()) => {
                        slots.put_reference(self.path.clone());
                        return None;
                    }
                    // Early (by the predictive lead only), a point not yet
                    // in view or seen may be by the time the path runs out:
                    // querying now replaced paths that would have been
                    // extrapolated (people_group_left: 4 queries, not 1).
                    Err(refusal) if early && refusal.lifts_closer => return None,
                    Err(refusal) => {
                        self.records.push(DecisionRecord::ExtrapolationRefused {
                            t: now.as_secs_f64(),
                            why: refusal.why,
                        });
                        QueryReason::ExtrapolationFailed
                    }
                }
            }
        };
        self.start_query(
            now,
            reason,
            capture,
            &scan.value,
            &image.value,
            context,
            perception,
        )
    }

    fn try_extrapolate(
        &mut self,
        now: Stamp,
        pose: Pose2,
        goal: Option<(f64, f64)>,
        scan: &convoi_core::scan::LaserScan,
        image: &RgbImage,
        perception: &mut dyn Perception,
    ) -> Result<(), Refusal> {
        let path = self.path.as_ref().ok_or(Refusal::firm("no path"))?;
        if path.extrapolated >= self.platform.reference.max_extrapolations as usize {
            return Err(Refusal::firm("extrapolated often enough: ask again"));
        }
        // A line that leads away from the goal is not the way there (the crossing,
        // the turn, the detour lie ahead), nor is one past the goal: ask the VLM instead.
        let extension = path
            .extrapolate_toward(self.platform.marking.row_spacing, goal)
            .map_err(|e| Refusal::firm(e.describe()))?;
        let point = extension.point;
        self.builder
            .build(scan, &mut self.map)
            .map_err(|_| Refusal::firm("unusable scan"))?;
        let p = pose.inverse_transform_point(Point2::new(point.0, point.1));
        // The stretch the robot will drive, from the path's last point to the
        // new one, must keep clear of the inflated obstacles of O_t and lie
        // where the scan saw free space (unknown space, beyond a return or
        // along an invalid beam, is not free). Half a cell of clearance is
        // forgiven: the grid cannot place an obstacle's edge closer than
        // that, and a path 0.75 m beside a lamp post (Spot's inflation is
        // 0.71 m) fell on either side of the line by the pose noise alone.
        // Checking the straight line from the robot instead refused points
        // down a clear sidewalk whenever that line grazed a post the path passes.
        let from = path
            .points
            .last()
            .map(|&(x, y)| pose.inverse_transform_point(Point2::new(x, y)))
            .unwrap_or(Point2::origin());
        let tolerance = -0.5 * self.map.geometry().resolution();
        if self.map.clearance(p.x, p.y) <= tolerance {
            return Err(Refusal::firm("on an obstacle of O_t"));
        }
        if self.map.segment_clearance((from.x, from.y), (p.x, p.y)) <= tolerance {
            return Err(Refusal::firm("an obstacle of O_t is in the way"));
        }
        let step = self.map.geometry().resolution();
        if !self.map.beams().segment_known_free_between(
            (from.x, from.y),
            (p.x, p.y),
            step,
            self.map.inflation_radius(),
        ) {
            return Err(Refusal::until_closer("not seen by the scan"));
        }
        // The image may not be the size the platform file gives (a camera
        // at another resolution, the simulator's reduced render): the
        // homography is scaled to it, as for marking.
        let cam = &self.platform.camera;
        let pixel = self
            .homography
            .for_image_size((cam.width, cam.height), image.dimensions())
            .map_err(|_| Refusal::firm("the camera image has no usable size"))?
            .to_pixel(p.x, p.y)
            .ok_or(Refusal::until_closer("behind the camera"))?;
        let (w, h) = image.dimensions();
        if !(pixel.0 >= 0.0 && pixel.1 >= 0.0 && pixel.0 < w as f64 && pixel.1 < h as f64) {
            return Err(Refusal::until_closer("off the image"));
        }
        match perception.is_paved(image, pixel, self.platform.reference.patch_size) {
            Some(true) => {}
            Some(false) => return Err(Refusal::firm("unpaved")),
            None => return Err(Refusal::firm("paved check unavailable")),
        }
        if let Some(path) = self.path.as_mut() {
            path.points.push(point);
            path.extrapolated += 1;
        }
        self.records.push(DecisionRecord::Extrapolated {
            t: now.as_secs_f64(),
            point,
            toward: if extension.toward_goal {
                "goal"
            } else {
                "line"
            },
        });
        Ok(())
    }

    #[allow(clippy::too_many_arguments)]
    fn start_query(
        &mut self,
        now: Stamp,
        reason: QueryReason,
        pose: Pose2,
        scan: &convoi_core::scan::LaserScan,
        image: &RgbImage,
        context: String,
        perception: &mut dyn Perception,
    ) -> Option<QueryRequest> {
        if let Err(e) = self.builder.build(scan, &mut self.map) {
            self.fail(now, 0, format!("cannot mark: {e}"));
            return None;
        }
        let ctx = self.catalogue.get(&context);
        let rows = ctx
            .and_then(|c| c.rows)
            .unwrap_or_else(|| self.platform.marker_rows());
        let params = MarkingParams {
            rows,
            columns: self.platform.marking.columns,
            row_spacing: self.platform.marking.row_spacing,
            column_spacing: self.platform.marking.column_spacing,
            mmvm: self.options.mmvm,
        };
        let cam = &self.platform.camera;
        let homography = match self
            .homography
            .for_image_size((cam.width, cam.height), image.dimensions())
        {
            Ok(h) => h,
            Err(e) => {
                self.fail(now, 0, e.to_string());
                return None;
            }
        };
        let marked = mark(image, &self.map, &homography, &params, &self.style);
        if marked.table.is_empty() {
            self.fail(
                now,
                0,
                "no free candidate to mark: every one is blocked or off the image".into(),
            );
            return None;
        }
        let count = u32::try_from(marked.table.len()).unwrap_or(u32::MAX);
        let prompt = match query_prompt(&self.catalogue, &self.options, &context, count) {
            Ok(p) => p,
            Err(e) => {
                self.fail(now, 0, e);
                return None;
            }
        };
        let jpeg = match encode_jpeg(&marked.image, 85) {
            Ok(j) => j,
            Err(e) => {
                self.fail(now, 0, e.to_string());
                return None;
            }
        };
        let id = self.next_id;
        self.next_id += 1;
        let table = Arc::new(marked.table);
        let paved = if self.platform.reference.check_answers && ctx.is_some_and(|c| c.check_paved) {
            super::answer_check::paved_verdicts(
                perception,
                image,
                &table,
                self.platform.reference.patch_size,
            )
        } else {
            Vec::new()
        };
        let request = QueryRequest {
            id,
            reason,
            jpeg: Arc::new(jpeg),
            marked: Arc::new(marked.image),
            table,
            behaviour: ctx.map(|c| c.behaviour.clone()).unwrap_or_default(),
            prompt,
            context,
            capture_pose: pose,
            sent_at: now,
            image: Arc::new(image.clone()),
            paved: Arc::new(paved),
            reask_of: None,
        };
        self.record_query(now, &request);
        Some(request)
    }

    /// The decision record of sending `request`.
    fn record_query(&mut self, now: Stamp, request: &QueryRequest) {
        self.records.push(DecisionRecord::Query {
            t: now.as_secs_f64(),
            id: request.id,
            reason: request.reason,
            context: request.context.clone(),
            markers: request.table.len(),
            prompt: request.prompt.clone(),
            table: request.table.as_ref().clone(),
        });
    }

    /// Delivers the answer to `query` at time `now` (the driver delivers
    /// each answer once, to the query in flight); a failure keeps the old
    /// path (or none: Q1) and schedules a retry. The new path is also
    /// published to `slots` for the control step.
    pub fn on_answer(
        &mut self,
        now: Stamp,
        query: &QueryRequest,
        answer: Answer,
        slots: &InputSlots,
    ) -> Option<&ReferencePath> {
        let id = query.id;
        let latency = now.seconds_since(query.sent_at);
        // Exponential moving average of answer times, for predictive querying.
        self.expected_latency = 0.7 * self.expected_latency + 0.3 * latency.max(0.0);
        let (numbers, source) = match answer {
            Ok(r) if !r.numbers.is_empty() => (r.numbers, r.source),
            Ok(_) => {
                self.fail(now, id, "the answer named no marker".into());
                return None;
            }
            Err(e) => {
                self.fail(now, id, e.message);
                return None;
            }
        };
        let points = match query.table.path(&numbers) {
            Ok(p) => p,
            Err(e) => {
                self.fail(now, id, e.to_string());
                return None;
            }
        };
        if self.platform.reference.check_answers && !self.answer_passes(now, query, &numbers) {
            return None;
        }
        let mut path =
            ReferencePath::from_robot_frame(&points, query.capture_pose, query.context.clone());
        let as_given = path.points.clone();
        // A last marker past the goal (the lattice is d_row apart) would
        // have the robot overshoot and curl back to it.
        let goal = slots.goal.load().as_deref().map(|g| g.value.position);
        let ends_short_of_goal_at = goal
            .and_then(|g| path.stop_short_of_goal(self.platform.marking.row_spacing, g))
            .and_then(|_| path.points.last().copied());
        self.records.push(DecisionRecord::Answer {
            t: now.as_secs_f64(),
            id,
            numbers,
            path: as_given,
            ends_short_of_goal_at,
            latency,
            source,
        });
        self.path = Some(path);
        self.behind_since = None;
        slots.put_reference(self.path.clone());
        self.path.as_ref()
    }

    /// The answer check of `numbers`, the answer to `query`: true when it
    /// passes. A failed answer is recorded with its failing markers; the
    /// first is asked again at the next tick without them, a failed re-ask
    /// is a failure (the old path, or Q1, stays; a retry after `retry_after`).
    fn answer_passes(&mut self, now: Stamp, query: &QueryRequest, numbers: &[u32]) -> bool {
        use convoi_core::answer_check::{AnswerToCheck, CheckParams, check_answer};
        let behind = self.behind_since.is_some();
        let previous = super::answer_check::previous_heading(
            self.path.as_ref().filter(|_| !behind),
            &query.context,
            query.capture_pose,
        );
        let failed = check_answer(
            &AnswerToCheck {
                numbers,
                table: &query.table,
                paved: &query.paved,
                previous_heading: previous,
            },
            &CheckParams::default(),
        );
        if failed.is_empty() {
            return true;
        }
        let why = super::answer_check::describe(&failed);
        let reask = if query.reask_of.is_none() {
            let id = self.next_id;
            let (catalogue, options) = (&self.catalogue, &self.options);
            super::answer_check::reask(
                query,
                &failed,
                id,
                |count| query_prompt(catalogue, options, &query.context, count),
                &self.style,
            )
            .inspect(|_| self.next_id += 1)
        } else {
            Err("a re-ask failed the answer check too".into())
        };
        self.records.push(DecisionRecord::Rejected {
            t: now.as_secs_f64(),
            id: query.id,
            numbers: numbers.to_vec(),
            failed: failed.clone(),
            asked_again: reask.is_ok(),
        });
        match reask {
            Ok(r) => {
                self.reask = Some(r);
                format!("answer rejected ({why}): asking again").clone_into(&mut self.why_no_path);
            }
            Err(e) => self.fail(now, query.id, format!("answer rejected ({why}); {e}")),
        }
        false
    }

    /// Drops the path (the planner falls back to Q1), saying `why` in the
    /// decision stream and `status` on the status.
    fn drop_path(&mut self, now: Stamp, slots: &InputSlots, why: &'static str, status: &str) {
        self.path = None;
        self.behind_since = None;
        slots.put_reference(None);
        self.records.push(DecisionRecord::ExtrapolationRefused {
            t: now.as_secs_f64(),
            why,
        });
        status.clone_into(&mut self.why_no_path);
    }

    /// Whether the robot, following a path, covered less than `stuck_distance`
    /// in the last `stuck_after` seconds (the window restarts when it moves on).
    fn stuck(&mut self, now: Stamp, pose: Pose2) -> bool {
        let o = self.options;
        if o.stuck_after <= 0.0 || self.path.is_none() {
            self.progress_mark = None;
            return false;
        }
        match self.progress_mark {
            Some((_, p0)) if (pose.x - p0.x).hypot(pose.y - p0.y) >= o.stuck_distance => {
                self.progress_mark = Some((now, pose));
                false
            }
            Some((t0, _)) if now.0.saturating_sub(t0.0) >= ns(o.stuck_after) => {
                self.progress_mark = Some((now, pose));
                true
            }
            Some(_) => false,
            None => {
                self.progress_mark = Some((now, pose));
                false
            }
        }
    }

    /// The driver abandoned `query` at `now` (past its deadline): a
    /// failure, and a retry after `retry_after`.
    pub fn on_abandoned(&mut self, now: Stamp, query: &QueryRequest, why: AnswerError) {
        self.fail(now, query.id, why.message);
    }

    /// A path in the odom frame is only as good as the odometry: when it
    /// jumps farther than the robot can drive in the time since the last
    /// tick (plus [`ODOMETRY_JUMP_SLACK`]), the path is dropped and a new one asked for.
    fn drop_path_if_odometry_jumped(&mut self, now: Stamp, pose: Pose2, slots: &InputSlots) {
        if let Some((t0, p0)) = self.last_pose {
            let moved = (pose.x - p0.x).hypot(pose.y - p0.y);
            let possible = self.platform.robot.max_linear_velocity * now.seconds_since(t0).max(0.0)
                + ODOMETRY_JUMP_SLACK;
            if moved > possible && self.path.is_some() {
                self.drop_path(
                    now,
                    slots,
                    "odometry jumped: path dropped",
                    "odometry jumped: asking again",
                );
            }
        }
        self.last_pose = Some((now, pose));
    }

    fn fail(&mut self, now: Stamp, id: u64, error: String) {
        self.retry_at = Stamp(now.0.saturating_add(ns(self.options.retry_after)));
        self.why_no_path = format!("query failed: {}", convoi_core::quoted::cut(&error));
        self.records.push(DecisionRecord::Failure {
            t: now.as_secs_f64(),
            id,
            error,
        });
    }
}

/// The prompt of a query in `context` about `count` markers: the context's
/// behaviour prompt, or the generic one (the no-CbP ablation, or no context).
fn query_prompt(
    catalogue: &Catalogue,
    options: &TaskOptions,
    context: &str,
    count: u32,
) -> Result<String, String> {
    let no_cbp = options.no_cbp || context == UNKNOWN_CONTEXT;
    prompt_for(catalogue, Some(context), no_cbp, count).map_err(|e| e.to_string())
}

/// `seconds` (a duration from the config) in nanoseconds, rounded.
fn ns(seconds: f64) -> i64 {
    Stamp::from_secs_f64(seconds).0
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::test_support::{PavedIs, shipped_turtlebot, stand_in_corridor};
    use convoi_core::synthetic::{LidarModel, corridor, scan};

    /// Perception that calls every patch paved and remembers where it was asked.
    #[derive(Default)]
    struct PavedEverywhere {
        asked: Vec<(f64, f64)>,
    }

    impl Perception for PavedEverywhere {
        fn context(&mut self, _image: &RgbImage) -> Option<ContextEstimate> {
            None
        }
        fn is_paved(&mut self, _image: &RgbImage, pixel: (f64, f64), _size: u32) -> Option<bool> {
            self.asked.push(pixel);
            Some(true)
        }
    }

    #[test]
    fn the_paved_check_projects_with_the_homography_of_the_image_received() {
        let platform = shipped_turtlebot();
        let cam = platform.camera.clone();
        let mut task = ReferenceTask::new(&platform, &Catalogue::default(), TaskOptions::default())
            .expect("the shipped camera has a homography");
        let pose = Pose2::default();
        // A straight path ahead: extrapolation extends it by d_row along x.
        task.path = Some(ReferencePath::from_robot_frame(
            &[(0.5, 0.0), (1.0, 0.0)],
            pose,
            "corridor",
        ));
        let lidar = LidarModel::full_circle(720);
        let scan = scan(&corridor(2.0), pose, &lidar);
        // The camera delivers half the platform file's size (another
        // resolution, or the simulator's reduced render).
        let image = RgbImage::new(cam.width / 2, cam.height / 2);
        let mut perception = PavedEverywhere::default();
        let result = task.try_extrapolate(Stamp::ZERO, pose, None, &scan, &image, &mut perception);
        assert_eq!(result, Ok(()), "extrapolation refused");
        let point = task
            .path()
            .and_then(|p| p.points.last().copied())
            .expect("a path");
        assert!(
            (point.0 - (1.0 + platform.marking.row_spacing)).abs() < 1e-9,
            "{point:?}"
        );
        let expected = platform
            .camera
            .homography()
            .and_then(|h| h.scaled(0.5, 0.5))
            .expect("a homography")
            .to_pixel(point.0, point.1)
            .expect("ahead of the camera");
        assert_eq!(perception.asked.len(), 1, "{:?}", perception.asked);
        let got = perception.asked[0];
        assert!(
            (got.0 - expected.0).abs() < 1e-6 && (got.1 - expected.1).abs() < 1e-6,
            "the patch was taken at {got:?}, the point is at {expected:?} on the {}×{} image",
            image.width(),
            image.height()
        );
    }

    #[test]
    fn refusals_that_coming_closer_can_lift_are_told_from_firm_ones() {
        let platform = shipped_turtlebot();
        let cam = platform.camera.clone();
        let pose = Pose2::default();
        let lidar = LidarModel::full_circle(720);
        let scan = scan(&corridor(2.0), pose, &lidar);
        let image = RgbImage::new(cam.width, cam.height);
        let refusal = |points: &[(f64, f64)], paved: bool| {
            let mut task =
                ReferenceTask::new(&platform, &Catalogue::default(), TaskOptions::default())
                    .expect("the shipped camera has a homography");
            task.path = Some(ReferencePath::from_robot_frame(points, pose, "corridor"));
            task.try_extrapolate(Stamp::ZERO, pose, None, &scan, &image, &mut PavedIs(paved))
                .expect_err("refused")
        };
        // Beyond what the scan saw (the lidar's range, or the grid): from
        // nearer it may be seen, so an early (predictive) check waits.
        let far = refusal(&[(0.5, 0.0), (40.0, 0.0)], true);
        assert_eq!(far.why, "not seen by the scan");
        assert!(far.lifts_closer);
        // Unpaved ground ahead stays unpaved: the VLM is asked at once.
        let unpaved = refusal(&[(0.5, 0.0), (1.0, 0.0)], false);
        assert_eq!(unpaved.why, "unpaved");
        assert!(!unpaved.lifts_closer);
        // So does a line into the corridor's wall.
        let wall = refusal(&[(0.5, 0.0), (1.0, 1.0)], true);
        assert!(!wall.lifts_closer, "{wall:?}");
    }

    /// Ticks `task` every 0.5 s from 0 to 5 s with the robot standing at
    /// `pose` in a corridor, the goal at x = 30; returns the queries' times
    /// and reasons, and what the status said before each tick.
    fn tick_standing_at(
        task: &mut ReferenceTask,
        pose: Pose2,
        slots: &InputSlots,
    ) -> (Vec<(f64, QueryReason)>, Vec<Option<String>>) {
        let platform = shipped_turtlebot();
        slots.put_goal(Stamp::from_secs_f64(0.0), (30.0, 0.0));
        let (mut queries, mut said) = (Vec::new(), Vec::new());
        for i in 0..=10 {
            let stamp = Stamp(i64::from(i) * 500_000_000);
            stand_in_corridor(slots, &platform, stamp, pose);
            said.push(task.not_following().map(str::to_owned));
            // A query sent stays in flight: nobody answers it here.
            let in_flight = !queries.is_empty();
            if let Some(q) = task.tick(stamp, slots, &mut PavedEverywhere::default(), in_flight) {
                queries.push((stamp.as_secs_f64(), q.reason));
            }
        }
        (queries, said)
    }

    fn task_with_path_from_origin() -> (ReferenceTask, InputSlots) {
        let platform = shipped_turtlebot();
        let options = TaskOptions {
            stuck_after: 0.0,
            ..TaskOptions::default()
        };
        let mut task = ReferenceTask::new(&platform, &Catalogue::default(), options)
            .expect("the shipped camera has a homography");
        let path = ReferencePath::from_robot_frame(
            &[(2.5, 0.0), (5.0, 0.0)],
            Pose2::default(),
            UNKNOWN_CONTEXT,
        );
        let slots = InputSlots::default();
        slots.put_reference(Some(path.clone()));
        task.path = Some(path);
        (task, slots)
    }

    #[test]
    fn a_path_behind_the_robot_is_dropped_and_asked_again_for_after_behind_after() {
        let behind_after = shipped_turtlebot().reference.behind_after;
        assert_eq!(behind_after, 3.0);
        // 7 m past the path's end, facing the goal: the paper's rule keeps
        // it (its last point is more than d_thresh away).
        let (mut task, slots) = task_with_path_from_origin();
        let (queries, said) = tick_standing_at(&mut task, Pose2::new(12.0, 0.0, 0.0), &slots);
        assert_eq!(
            queries,
            vec![(3.0, QueryReason::PathBehind)],
            "{:#?}",
            task.records()
        );
        assert!(task.path().is_none() && slots.reference.load().is_none());
        assert!(task.records().iter().any(|r| matches!(
            r,
            DecisionRecord::ExtrapolationRefused { t, why }
                if *t == 3.0 && *why == "the path lies behind the robot: path dropped"
        )));
        // The status: following until the first tick sees it behind, then
        // why not, then that it is being asked again for.
        assert_eq!(said[0], None);
        assert_eq!(said[1].as_deref(), Some("the path lies behind the robot"));
        assert_eq!(
            said[7].as_deref(),
            Some("the path lay behind the robot: asking again")
        );
        // The decision stream names the reason.
        assert_eq!(
            serde_json::to_value(QueryReason::PathBehind).ok(),
            Some(serde_json::json!("path_behind"))
        );

        // At the path's start, facing along it: kept, no query.
        let (mut task, slots) = task_with_path_from_origin();
        let (queries, said) = tick_standing_at(&mut task, Pose2::new(0.5, 0.0, 0.0), &slots);
        assert!(queries.is_empty(), "{queries:?}");
        assert!(task.path().is_some());
        assert!(said.iter().all(Option::is_none), "{said:?}");
        // Turned round by it, the path between the robot and the goal: kept too.
        let (mut task, slots) = task_with_path_from_origin();
        let (queries, _) = tick_standing_at(
            &mut task,
            Pose2::new(0.5, 0.0, std::f64::consts::PI),
            &slots,
        );
        assert!(queries.is_empty(), "{queries:?}");
    }

    /// Terrain everywhere; a patch is paved when its centre lies in the
    /// left half of the image (the robot's left).
    struct PavedOnTheLeft;

    impl Perception for PavedOnTheLeft {
        fn context(&mut self, _image: &RgbImage) -> Option<ContextEstimate> {
            Some(ContextEstimate {
                name: "terrain".into(),
                probabilities: vec![("terrain".into(), 1.0)],
            })
        }
        fn is_paved(&mut self, image: &RgbImage, pixel: (f64, f64), _size: u32) -> Option<bool> {
            Some(pixel.0 < f64::from(image.width()) / 2.0)
        }
    }

    fn terrain_catalogue(check_paved: bool) -> Catalogue {
        let mut c = Catalogue::default();
        c.context.push(convoi_core::config::Context {
            name: "terrain".into(),
            description: "an outdoor area".into(),
            behaviour: "stays on the paved sidewalk".into(),
            rows: None,
            check_paved,
        });
        c
    }

    fn answer(numbers: &[u32]) -> Answer {
        Ok(Reply::stand_in(numbers.to_vec(), "test"))
    }

    /// A marker of `q` on the robot's right (unpaved) and one on its left (paved).
    fn right_and_left(q: &QueryRequest) -> (u32, u32) {
        let right = q.table.markers.iter().find(|m| m.point.1 < -0.5);
        let left = q.table.markers.iter().find(|m| m.point.1 > 0.5);
        match (right, left) {
            (Some(r), Some(l)) => (r.number, l.number),
            _ => panic!("markers on both sides: {:?}", q.table.markers),
        }
    }

    #[test]
    fn an_answer_on_unpaved_ground_is_rejected_and_asked_again_once_without_it() {
        let mut platform = shipped_turtlebot();
        platform.marking.column_spacing = 1.0;
        let mut task =
            ReferenceTask::new(&platform, &terrain_catalogue(true), TaskOptions::default())
                .expect("the shipped camera has a homography");
        let slots = InputSlots::default();
        slots.put_goal(Stamp::ZERO, (30.0, 0.0));
        let mut perception = PavedOnTheLeft;
        stand_in_corridor(&slots, &platform, Stamp::ZERO, Pose2::default());
        let first = task
            .tick(Stamp::ZERO, &slots, &mut perception, false)
            .expect("a first query");
        assert_eq!(first.paved.len(), first.table.len());
        let (right, _) = right_and_left(&first);
        // The right-hand marker fails: no path, a rejection naming it, and
        // the same image asked about again at the next tick without it.
        let t1 = Stamp(2_000_000_000);
        assert!(
            task.on_answer(t1, &first, answer(&[right]), &slots)
                .is_none()
        );
        let rejected = task.records().iter().find_map(|r| match r {
            DecisionRecord::Rejected {
                failed,
                asked_again,
                ..
            } => Some((failed.clone(), *asked_again)),
            _ => None,
        });
        assert_eq!(
            rejected,
            Some((
                vec![convoi_core::answer_check::FailedMarker {
                    number: right,
                    failure: convoi_core::answer_check::CheckFailure::Unpaved,
                }],
                true
            ))
        );
        assert!(task.path().is_none());
        let again = task
            .tick(t1, &slots, &mut perception, false)
            .expect("the re-ask");
        assert_eq!(again.reason, QueryReason::AnswerRejected);
        assert_eq!(again.reask_of, Some(first.id));
        assert_eq!(again.capture_pose, first.capture_pose);
        // Left out: the failing marker and every other one CLIP called unpaved.
        let paved = first.paved.iter().filter(|p| **p == Some(true)).count();
        assert_eq!(again.table.len(), paved);
        assert!(again.table.len() < first.table.len() - 1);
        assert!(again.table.markers.iter().all(|m| m.point.1 > 0.0));
        assert!(
            again.prompt.contains(&again.table.len().to_string()),
            "{}",
            again.prompt
        );
        // A re-ask that fails too (a far marker, then a near one: out of
        // order) is a failure: nothing more is asked at once.
        let far = again.table.markers.iter().max_by_key(|m| m.row);
        let near = again.table.markers.iter().min_by_key(|m| m.row);
        let (far, near) = match (far, near) {
            (Some(f), Some(n)) if f.row > n.row => (f.number, n.number),
            _ => panic!("two rows on the left: {:?}", again.table.markers),
        };
        let t2 = Stamp(4_000_000_000);
        assert!(
            task.on_answer(t2, &again, answer(&[far, near]), &slots)
                .is_none()
        );
        assert!(
            task.records()
                .iter()
                .any(|r| matches!(r, DecisionRecord::Failure { id, .. } if *id == again.id))
        );
        assert!(task.tick(t2, &slots, &mut perception, false).is_none());
        // A paved answer is driven.
        stand_in_corridor(&slots, &platform, Stamp(6_000_000_000), Pose2::default());
        let third = task
            .tick(Stamp(6_000_000_000), &slots, &mut perception, false)
            .expect("a retry after retry_after");
        let (_, left3) = right_and_left(&third);
        assert!(
            task.on_answer(Stamp(8_000_000_000), &third, answer(&[left3]), &slots)
                .is_some()
        );
    }

    #[test]
    fn without_the_check_an_unpaved_answer_is_driven_and_none_is_asked_about() {
        let mut platform = shipped_turtlebot();
        platform.marking.column_spacing = 1.0;
        for (check_paved, check_answers) in [(true, false), (false, true)] {
            platform.reference.check_answers = check_answers;
            let mut task = ReferenceTask::new(
                &platform,
                &terrain_catalogue(check_paved),
                TaskOptions::default(),
            )
            .expect("the shipped camera has a homography");
            let slots = InputSlots::default();
            slots.put_goal(Stamp::ZERO, (30.0, 0.0));
            stand_in_corridor(&slots, &platform, Stamp::ZERO, Pose2::default());
            let q = task
                .tick(Stamp::ZERO, &slots, &mut PavedOnTheLeft, false)
                .expect("a first query");
            assert!(q.paved.is_empty());
            let (right, _) = right_and_left(&q);
            assert!(
                task.on_answer(Stamp(2_000_000_000), &q, answer(&[right]), &slots)
                    .is_some()
            );
        }
    }
}
