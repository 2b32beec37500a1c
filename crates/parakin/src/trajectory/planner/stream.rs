//! The public faces: a stream of samples ([`PlanStream`]), and a whole plan ([`Plan`]).

#[allow(unused_imports)]
use crate::prelude::*;

use super::*;

/// A streaming planner: an iterator of trajectory samples at t = k Ts, planned as the segments
/// arrive, in memory bounded by the look-ahead window.
#[derive(Debug)]
pub struct PlanStream<I> {
    maker: PieceMaker<I>,
    pieces: VecDeque<PlanPiece>,
    k: u64,
    done: bool,
    /// The previous sample's acceleration in the plane (for the sampled jerk).
    last_accel: Option<crate::math::Vector2<Real>>,
}

impl<I: Iterator<Item = Result<SegmentSpec>>> PlanStream<I> {
    /// Plans `segments` (each starting where the previous ends) with `options`.
    pub fn new(segments: I, options: PlanOptions) -> Result<Self> {
        let maker = PieceMaker::new(segments, options)?;
        Ok(Self { maker, pieces: VecDeque::new(), k: 0, done: false, last_accel: None })
    }

    /// What the planner did so far (complete once the stream is exhausted).
    #[must_use]
    pub fn summary(&self) -> &PlanSummary {
        &self.maker.summary
    }

    fn ts(&self) -> Real {
        self.maker.opts.ts
    }
}

impl<I: Iterator<Item = Result<SegmentSpec>>> Iterator for PlanStream<I> {
    type Item = Result<TrajectorySample>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.done {
            return None;
        }
        let ts = self.ts();
        let k = self.k;
        // Pieces until one starts after t_k (or the plan ends).
        loop {
            let started = self.pieces.back().is_some_and(|p| p.start.since(k, ts) < -TIME_EPS);
            if started || self.maker.finished && self.maker.out.is_empty() {
                break;
            }
            match self.maker.next_piece() {
                Some(Ok(p)) => self.pieces.push_back(p),
                Some(Err(e)) => {
                    self.done = true;
                    return Some(Err(e));
                }
                None => break,
            }
        }
        while self.pieces.len() >= 2 && self.pieces[1].start.since(k, ts) >= -TIME_EPS {
            self.pieces.pop_front();
        }
        let total = self.maker.clock.k + u64::from(self.maker.clock.frac > 0.0);
        if self.maker.finished && self.maker.out.is_empty() && k > total {
            self.done = true;
            return None;
        }
        let p = self.pieces.front()?;
        let s = p.eval(p.start.since(k, ts), k as Real * ts);
        let a = s.acceleration.xy();
        if let Some(last) = self.last_accel {
            let sampled = &mut self.maker.summary.max_sampled_jerk;
            *sampled = sampled.max((a - last).norm() / ts);
        }
        self.last_accel = Some(a);
        self.k += 1;
        Some(Ok(s))
    }
}

/// A planned path, held whole: its pieces, sampled on demand.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// Sampling period Ts \[s\].
    pub ts: Real,
    /// The polynomial pieces, in order.
    pub pieces: Vec<PlanPiece>,
    /// What the planner did.
    pub summary: PlanSummary,
    total: u64,
}

impl Plan {
    /// Plans `path` at sampling period `ts`.
    pub fn new(path: &PathSpec, ts: Real) -> Result<Self> {
        Self::with_options(path, PlanOptions::of(path, ts))
    }

    /// Plans `path` at `ts` within the drive limits of `robot` (where the limits set them). The
    /// robot is taken as the estimators take it (`Robot` or `Arc<Robot>`): a shared one is not copied.
    pub fn with_robot(path: &PathSpec, ts: Real, robot: impl Into<Arc<Robot>>) -> Result<Self> {
        Self::with_options(path, PlanOptions { robot: Some(robot.into()), ..PlanOptions::of(path, ts) })
    }

    /// Plans `path` with explicit options (its start, limits and jump setting are taken from
    /// `options`).
    pub fn with_options(path: &PathSpec, options: PlanOptions) -> Result<Self> {
        let ts = options.ts;
        let mut maker = PieceMaker::new(path.segments.iter().cloned().map(Ok), options)?;
        let mut pieces = Vec::new();
        while let Some(p) = maker.next_piece() {
            pieces.push(p?);
        }
        let total = maker.clock.k + u64::from(maker.clock.frac > 0.0);
        Ok(Self { ts, pieces, summary: maker.summary, total })
    }

    /// Total number of sampling periods (the last sample is k = this).
    #[must_use]
    pub fn total_samples(&self) -> u64 {
        self.total
    }

    /// Duration \[s\].
    #[must_use]
    pub fn duration(&self) -> Real {
        self.total as Real * self.ts
    }

    /// Path length, blends included \[m\].
    #[must_use]
    pub fn length(&self) -> Real {
        self.summary.length
    }

    /// Jumps of the normal acceleration at junctions.
    #[must_use]
    pub fn curvature_jumps(&self) -> &[CurvatureJump] {
        &self.summary.jumps
    }

    /// The sample at t = k Ts (eq. 15): pose, velocity and acceleration decomposed in x and y.
    #[must_use]
    pub fn sample(&self, k: u64) -> TrajectorySample {
        let k = k.min(self.total);
        let ts = self.ts;
        let i = self.pieces.partition_point(|p| p.start.since(k, ts) >= -TIME_EPS).saturating_sub(1);
        let p = &self.pieces[i];
        p.eval(p.start.since(k, ts), k as Real * ts)
    }

    /// The trajectory at any time t in [0, duration] \[s\], between the samples too (its
    /// velocity and acceleration as at a sample): to see what happens within a period.
    #[must_use]
    pub fn at(&self, t: Real) -> TrajectorySample {
        let t = t.clamp(0.0, self.duration());
        let i = self.pieces.partition_point(|p| p.start.t(self.ts) <= t + TIME_EPS).saturating_sub(1);
        let p = &self.pieces[i];
        p.eval((t - p.start.t(self.ts)).max(0.0), t)
    }

    /// The largest change of the acceleration in the plane between consecutive samples, per
    /// period \[m/s^3\] (see [`PlanSummary::max_sampled_jerk`]; this samples the whole plan).
    #[must_use]
    pub fn sampled_jerk(&self) -> Real {
        let mut last = self.sample(0).acceleration.xy();
        let mut m: Real = 0.0;
        for k in 1..=self.total {
            let a = self.sample(k).acceleration.xy();
            m = m.max((a - last).norm() / self.ts);
            last = a;
        }
        m
    }

    /// All samples, k = 0 ..= total.
    #[must_use]
    pub fn samples(&self) -> Vec<TrajectorySample> {
        (0..=self.total).map(|k| self.sample(k)).collect()
    }
}
