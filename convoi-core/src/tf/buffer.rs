//! The transform tree and the recent history of each of its transforms.

use super::error::{TfError, TfInsertError};
use super::interpolate::interpolate;
use crate::time::Stamp;
use nalgebra::Isometry3;
use std::collections::{HashMap, VecDeque};

/// How long a time-stamped transform is kept after a newer one of the same
/// frame: tf2's default buffer length, 10 s.
pub const DEFAULT_CACHE: Stamp = Stamp(10_000_000_000);

/// The most samples kept of one frame's transform, however fast it is
/// published (10 s at 200 Hz): a flood cannot grow the buffer without bound.
pub const MAX_SAMPLES_PER_FRAME: usize = 2000;

/// The most frames the tree holds: a flood of made-up frame names cannot
/// grow it without bound.
pub const MAX_FRAMES: usize = 1000;

/// When to look a transform up.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TimeQuery {
    /// The newest time every transform of the chain is known at (tf2's time 0).
    Latest,
    /// At this stamp, interpolated between the samples around it.
    At(Stamp),
}

/// A child frame's transform to its parent: `parent_T_child`.
#[derive(Debug, Clone)]
enum Samples {
    /// From `/tf_static`: valid at every time.
    Static(Isometry3<f64>),
    /// From `/tf`: samples in stamp order.
    Dynamic(VecDeque<(Stamp, Isometry3<f64>)>),
}

#[derive(Debug, Clone)]
struct Edge {
    parent: usize,
    samples: Samples,
}

#[derive(Debug, Clone)]
struct Frame {
    name: String,
    edge: Option<Edge>,
}

/// The transform tree: each frame has at most one parent; a lookup walks
/// from both frames to their common ancestor and composes the transforms
/// on the way, each at the time asked (interpolated), as tf2 does.
#[derive(Debug, Clone)]
pub struct TfBuffer {
    names: HashMap<String, usize>,
    frames: Vec<Frame>,
    cache: Stamp,
}

impl Default for TfBuffer {
    fn default() -> Self {
        Self::new(DEFAULT_CACHE)
    }
}

/// A frame name as tf2 keeps it: without a leading `/`.
fn clean(name: &str) -> &str {
    name.strip_prefix('/').unwrap_or(name)
}

impl TfBuffer {
    /// An empty tree that keeps `cache` of history behind each frame's newest transform.
    pub fn new(cache: Stamp) -> Self {
        Self {
            names: HashMap::new(),
            frames: Vec::new(),
            cache,
        }
    }

    /// Whether any transform has named `frame`.
    pub fn has_frame(&self, frame: &str) -> bool {
        self.names.contains_key(clean(frame))
    }

    /// The parent of `frame`, if it has one.
    pub fn parent_of(&self, frame: &str) -> Option<&str> {
        let i = *self.names.get(clean(frame))?;
        let edge = self.frames[i].edge.as_ref()?;
        Some(&self.frames[edge.parent].name)
    }

    fn index(&mut self, name: &str) -> Result<usize, TfInsertError> {
        if let Some(&i) = self.names.get(name) {
            return Ok(i);
        }
        if self.frames.len() >= MAX_FRAMES {
            return Err(TfInsertError::TooManyFrames {
                frame: crate::quoted::cut(name).into_owned(),
                max: MAX_FRAMES,
            });
        }
        self.frames.push(Frame {
            name: name.to_string(),
            edge: None,
        });
        self.names.insert(name.to_string(), self.frames.len() - 1);
        Ok(self.frames.len() - 1)
    }

    /// Whether `ancestor` is `frame` or above it in the tree (a frame below
    /// odom moves with the robot; one above it is fixed in the world).
    pub fn is_ancestor(&self, ancestor: &str, frame: &str) -> bool {
        match (
            self.names.get(clean(ancestor)),
            self.names.get(clean(frame)),
        ) {
            (Some(&a), Some(&f)) => self.is_at_or_above(a, f),
            _ => false,
        }
    }

    /// Whether `ancestor` is `frame` or above it.
    fn is_at_or_above(&self, ancestor: usize, mut frame: usize) -> bool {
        for _ in 0..=self.frames.len() {
            if frame == ancestor {
                return true;
            }
            match &self.frames[frame].edge {
                Some(e) => frame = e.parent,
                None => return false,
            }
        }
        false
    }

    /// Adds `parent_T_child` (maps points of `child` into `parent`) at
    /// `stamp`; `is_static` for `/tf_static` (valid at every time). A child
    /// given a new parent forgets its old one. Refused: empty names, a frame
    /// its own parent, a transform that would close a loop, a non-finite
    /// transform, and a sample older than the kept history.
    pub fn set_transform(
        &mut self,
        parent: &str,
        child: &str,
        stamp: Stamp,
        transform: Isometry3<f64>,
        is_static: bool,
    ) -> Result<(), TfInsertError> {
        let (parent, child) = (clean(parent), clean(child));
        if parent.is_empty() || child.is_empty() {
            return Err(TfInsertError::EmptyFrame {
                parent: crate::quoted::cut(parent).into_owned(),
                child: crate::quoted::cut(child).into_owned(),
            });
        }
        if parent == child {
            return Err(TfInsertError::SelfParent(
                crate::quoted::cut(child).into_owned(),
            ));
        }
        let finite = transform.translation.vector.iter().all(|v| v.is_finite())
            && transform.rotation.coords.iter().all(|v| v.is_finite());
        if !finite {
            return Err(TfInsertError::NotFinite {
                parent: crate::quoted::cut(parent).into_owned(),
                child: crate::quoted::cut(child).into_owned(),
            });
        }
        let p = self.index(parent)?;
        let c = self.index(child)?;
        if self.is_at_or_above(c, p) {
            return Err(TfInsertError::Loop {
                parent: crate::quoted::cut(parent).into_owned(),
                child: crate::quoted::cut(child).into_owned(),
            });
        }
        let cache = self.cache;
        let edge = &mut self.frames[c].edge;
        match (edge.as_mut(), is_static) {
            (Some(e), false) if e.parent == p => {
                if let Samples::Dynamic(samples) = &mut e.samples {
                    let newest = samples.back().map_or(stamp, |s| s.0.max(stamp));
                    if newest.0.saturating_sub(stamp.0) > cache.0 {
                        return Err(TfInsertError::TooOld {
                            parent: crate::quoted::cut(parent).into_owned(),
                            child: crate::quoted::cut(child).into_owned(),
                            stamp,
                            newest,
                        });
                    }
                    // In stamp order; a repeated stamp replaces its sample.
                    let at = samples.partition_point(|s| s.0 < stamp);
                    if samples.get(at).is_some_and(|s| s.0 == stamp) {
                        samples[at].1 = transform;
                    } else {
                        samples.insert(at, (stamp, transform));
                    }
                    while samples
                        .front()
                        .is_some_and(|s| newest.0.saturating_sub(s.0.0) > cache.0)
                        || samples.len() > MAX_SAMPLES_PER_FRAME
                    {
                        samples.pop_front();
                    }
                    return Ok(());
                }
                *edge = Some(Edge {
                    parent: p,
                    samples: Samples::Dynamic(VecDeque::from([(stamp, transform)])),
                });
            }
            (_, true) => {
                *edge = Some(Edge {
                    parent: p,
                    samples: Samples::Static(transform),
                });
            }
            (_, false) => {
                *edge = Some(Edge {
                    parent: p,
                    samples: Samples::Dynamic(VecDeque::from([(stamp, transform)])),
                });
            }
        }
        Ok(())
    }

    /// The frames from `frame` up to its root, `frame` first.
    fn chain(&self, mut frame: usize) -> Vec<usize> {
        let mut out = vec![frame];
        while let Some(e) = &self.frames[frame].edge {
            frame = e.parent;
            if out.len() > self.frames.len() {
                break; // cannot happen: loops are refused
            }
            out.push(frame);
        }
        out
    }

    /// The newest time at which every dynamic transform on `edges` is known
    /// (`None`: all static).
    fn latest_common(&self, edges: &[usize]) -> Option<Stamp> {
        edges
            .iter()
            .filter_map(|&f| match &self.frames[f].edge.as_ref()?.samples {
                Samples::Static(_) => None,
                Samples::Dynamic(s) => s.back().map(|s| s.0),
            })
            .min()
    }

    /// `parent_T_child` of frame `f` at `t`.
    fn edge_at(
        &self,
        f: usize,
        t: Option<Stamp>,
        names: (&str, &str),
    ) -> Result<Isometry3<f64>, TfError> {
        let Some(edge) = &self.frames[f].edge else {
            return Ok(Isometry3::identity());
        };
        let samples = match &edge.samples {
            Samples::Static(iso) => return Ok(*iso),
            Samples::Dynamic(s) => s,
        };
        let (Some(oldest), Some(newest)) = (samples.front(), samples.back()) else {
            return Ok(Isometry3::identity());
        };
        let Some(t) = t else {
            return Ok(newest.1);
        };
        let extrapolation = || TfError::Extrapolation {
            target: names.0.to_string(),
            source_frame: names.1.to_string(),
            parent: self.frames[edge.parent].name.clone(),
            child: self.frames[f].name.clone(),
            requested: t,
            oldest: oldest.0,
            newest: newest.0,
        };
        if t < oldest.0 || t > newest.0 {
            return Err(extrapolation());
        }
        let after = samples.partition_point(|s| s.0 < t);
        let b = &samples[after];
        if b.0 == t || after == 0 {
            return Ok(b.1);
        }
        let a = &samples[after - 1];
        let fraction = t.seconds_since(a.0) / b.0.seconds_since(a.0);
        Ok(interpolate(&a.1, &b.1, fraction))
    }

    /// `target_T_source`, the transform that maps points of `source` into
    /// `target` (tf2's `lookupTransform(target, source, time)`), and the time
    /// it holds at (`None` when every transform on the way is static).
    pub fn lookup(
        &self,
        target: &str,
        source: &str,
        time: TimeQuery,
    ) -> Result<(Isometry3<f64>, Option<Stamp>), TfError> {
        let (target, source) = (clean(target), clean(source));
        let names = (target, source);
        let find = |name: &str| {
            self.names
                .get(name)
                .copied()
                .ok_or_else(|| TfError::UnknownFrame {
                    target: target.to_string(),
                    source_frame: source.to_string(),
                    missing: name.to_string(),
                })
        };
        let (t, s) = (find(target)?, find(source)?);
        let (up_t, up_s) = (self.chain(t), self.chain(s));
        let Some(&common) = up_s.iter().find(|f| up_t.contains(f)) else {
            return Err(TfError::NotConnected {
                target: target.to_string(),
                source_frame: source.to_string(),
                target_root: up_t
                    .last()
                    .map_or("", |&f| &self.frames[f].name)
                    .to_string(),
                source_root: up_s
                    .last()
                    .map_or("", |&f| &self.frames[f].name)
                    .to_string(),
            });
        };
        // The frames whose edge (to their parent) lies on the way.
        let below = |up: &[usize]| -> Vec<usize> {
            up.iter().copied().take_while(|&f| f != common).collect()
        };
        let (from_s, from_t) = (below(&up_s), below(&up_t));
        let at = match time {
            TimeQuery::Latest => {
                let edges: Vec<usize> = from_s.iter().chain(&from_t).copied().collect();
                self.latest_common(&edges)
            }
            TimeQuery::At(t) => Some(t),
        };
        let mut common_t_source = Isometry3::identity();
        for &f in &from_s {
            common_t_source = self.edge_at(f, at, names)? * common_t_source;
        }
        let mut common_t_target = Isometry3::identity();
        for &f in &from_t {
            common_t_target = self.edge_at(f, at, names)? * common_t_target;
        }
        let dynamic = from_s.iter().chain(&from_t).any(|&f| {
            matches!(
                self.frames[f].edge.as_ref().map(|e| &e.samples),
                Some(Samples::Dynamic(_))
            )
        });
        Ok((
            common_t_target.inverse() * common_t_source,
            at.filter(|_| dynamic),
        ))
    }

    /// The newest `target_T_source`, refused when it holds at a time more
    /// than `tolerance_s` before `now` (a static chain is never old).
    pub fn lookup_fresh(
        &self,
        target: &str,
        source: &str,
        now: Stamp,
        tolerance_s: f64,
    ) -> Result<Isometry3<f64>, TfError> {
        let (iso, at) = self.lookup(target, source, TimeQuery::Latest)?;
        if let Some(at) = at {
            let age_s = now.seconds_since(at);
            if age_s > tolerance_s {
                return Err(TfError::Stale {
                    target: clean(target).to_string(),
                    source_frame: clean(source).to_string(),
                    age_s,
                    tolerance_s,
                });
            }
        }
        Ok(iso)
    }
}
