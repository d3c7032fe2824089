//! What a measurement yields: image error, timing and deterministic work.

use super::*;

/// Image error of one render against a reference.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImageError {
    /// Root-mean-square difference in 8-bit levels over all channels.
    pub rmse: f64,
    /// `20 log10(255 / rmse)`, infinite for identical images.
    pub psnr: f64,
    /// Percentage of pixels with any channel different.
    pub changed_pct: f64,
}

/// Compares two images of the same size.
///
/// # Panics
/// When the sizes differ.
pub fn image_error(a: &Rgb8Image, b: &Rgb8Image) -> ImageError {
    assert_eq!(
        (a.width, a.height),
        (b.width, b.height),
        "images of different sizes"
    );
    let mut sq = 0.0;
    let mut changed = 0usize;
    for (pa, pb) in a.data.chunks_exact(3).zip(b.data.chunks_exact(3)) {
        let mut differs = false;
        for c in 0..3 {
            let d = pa[c] as f64 - pb[c] as f64;
            sq += d * d;
            differs |= pa[c] != pb[c];
        }
        changed += differs as usize;
    }
    let pixels = (a.width as usize * a.height as usize).max(1);
    let rmse = (sq / (3 * pixels) as f64).sqrt();
    let psnr = if rmse == 0.0 {
        f64::INFINITY
    } else {
        20.0 * (255.0 / rmse).log10()
    };
    ImageError {
        rmse,
        psnr,
        changed_pct: 100.0 * changed as f64 / pixels as f64,
    }
}

/// The CPU times of a row's timed runs, in run order.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Timing {
    /// The duration of each run, in the order they ran.
    pub runs: Vec<Duration>,
}

impl Timing {
    pub(super) fn sorted(&self) -> Vec<Duration> {
        let mut v = self.runs.clone();
        v.sort();
        v
    }

    /// The median run (the mean of the middle two for an even count); zero without runs.
    pub fn median(&self) -> Duration {
        let v = self.sorted();
        match v.len() {
            0 => Duration::ZERO,
            n if n % 2 == 1 => v[n / 2],
            n => (v[n / 2 - 1] + v[n / 2]) / 2,
        }
    }

    /// The fastest run.
    pub fn min(&self) -> Duration {
        self.runs.iter().copied().min().unwrap_or_default()
    }

    /// The slowest run.
    pub fn max(&self) -> Duration {
        self.runs.iter().copied().max().unwrap_or_default()
    }

    /// The `q` quantile (0..=1) of the runs, interpolated between the nearest two.
    pub fn quantile(&self, q: f64) -> Duration {
        let v = self.sorted();
        if v.is_empty() {
            return Duration::ZERO;
        }
        let at = q.clamp(0.0, 1.0) * (v.len() - 1) as f64;
        let (i, frac) = (at.floor() as usize, at.fract());
        let lo = v[i].as_secs_f64();
        let hi = v[(i + 1).min(v.len() - 1)].as_secs_f64();
        Duration::from_secs_f64(lo + frac * (hi - lo))
    }

    /// Half the interquartile range over the median, in percent: how far a typical run is from
    /// the median (0 for a single run; see [`Timing::runs`] for how many there were). Unlike the
    /// range, it does not grow with the number of runs.
    pub fn spread_pct(&self) -> f64 {
        let m = self.median().as_secs_f64();
        if m == 0.0 {
            return 0.0;
        }
        50.0 * (self.quantile(0.75) - self.quantile(0.25)).as_secs_f64() / m
    }

    /// The median run, in milliseconds.
    pub fn median_ms(&self) -> f64 {
        self.median().as_secs_f64() * 1e3
    }

    /// The fastest run in ms: what the table's bars, the order of its Pareto front and the chart
    /// use. On a shared machine, other work only ever slows a run down, and for seconds at a
    /// time: on this project's 2-core machine whole stretches of a sweep ran 30-45 % slower
    /// (load average 1-3, no steal time), which moved rows' medians apart by up to 46 % in 3 of
    /// 12 sweeps, while the fastest runs of rows doing the same work stayed within 12 % in all
    /// of them (`cargo bench --bench cost`, docs/cost.md).
    pub fn fastest_ms(&self) -> f64 {
        self.min().as_secs_f64() * 1e3
    }
}

/// Calls `run` (one timed render, returning its CPU time) until the budget is met (see
/// [`Budget`]). The measuring protocol on its own, so that it can be tested without a clock.
pub fn time_runs(budget: &Budget, mut run: impl FnMut() -> Duration) -> Timing {
    let one = Budget {
        rounds: 1,
        ..*budget
    };
    time_interleaved(&one, 1, |_| run(), |_| {}).remove(0)
}

/// Times `rows` rows (`run(i)` renders row `i` once and returns its CPU time) until each meets
/// the budget, in `budget.rounds` interleaved rounds: in round `k` of `R` each unfinished row runs
/// until its runs add up to `k / R` of the budget (not at all if they already do: a row of long
/// runs runs in some rounds only, spread over the sweep), and in the last round until it meets
/// the budget. So every row is sampled across the whole sweep, and a change of load on a
/// shared machine (another process starting to compile) shifts all rows alike instead of making
/// the rows timed during it look slow. `round(k)` is called before each round.
pub fn time_interleaved(
    budget: &Budget,
    rows: usize,
    mut run: impl FnMut(usize) -> Duration,
    mut round: impl FnMut(u32),
) -> Vec<Timing> {
    let mut t = vec![Timing::default(); rows];
    let mut total = vec![Duration::ZERO; rows];
    let rounds = budget.rounds.max(1);
    for k in 1..=rounds {
        round(k);
        let share = budget.min_cpu * k / rounds;
        for i in 0..rows {
            // A row ahead of its share (one long run) waits for a later round.
            while !budget.met(t[i].runs.len(), total[i]) && (k == rounds || total[i] < share) {
                let d = run(i);
                t[i].runs.push(d);
                total[i] += d;
            }
        }
    }
    t
}

/// The deterministic cost of one render: what it traced and what its queries did.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Work {
    /// Pixels rendered.
    pub pixels: u64,
    /// Rays cast, by kind.
    pub rays: RayCounts,
    /// World queries, bounding tests, exact tests and self-hits.
    pub work: WorkCounts,
}

impl Work {
    pub(super) fn per(&self, n: u64, d: u64) -> f64 {
        if d == 0 { 0.0 } else { n as f64 / d as f64 }
    }
    /// Rays per pixel.
    pub fn rays_per_pixel(&self) -> f64 {
        self.per(self.rays.total(), self.pixels)
    }
    /// Exact intersection tests per pixel.
    pub fn tests_per_pixel(&self) -> f64 {
        self.per(self.work.tests, self.pixels)
    }
    /// Self-hits per pixel.
    pub fn self_hits_per_pixel(&self) -> f64 {
        self.per(self.work.self_hits, self.pixels)
    }
    /// World queries per ray.
    pub fn queries_per_ray(&self) -> f64 {
        self.per(self.work.queries, self.rays.total())
    }
    /// Exact intersection tests per ray.
    pub fn tests_per_ray(&self) -> f64 {
        self.per(self.work.tests, self.rays.total())
    }
}
