//! A pause on the bar inside a detected movement: a pointing movement and the return after
//! it, detected as one when the arm paused on the bar too briefly for the movement to close.

use super::close::Motion;
use super::refine::mean;
use super::segmenter::Segmenter;
use super::verdict::{pointing_test, posture_test, PointingTolerance};

/// A pause must be told from motion at this fraction of the movement's peak speed: with
/// more noise (or a slower movement) the centred window cannot see a pause.
const PAUSE_RESOLUTION: f64 = 0.2;

/// Where a detected movement splits at a pause on the bar.
#[derive(Debug, Clone, Copy)]
pub(super) struct BarPause {
    /// Refined offset of the first movement (global index).
    pub off: usize,
    /// Last sample of the pause: the end of the first movement's final rest.
    pub last: usize,
    /// Length of the pause (s).
    pub settled: f64,
    /// The second movement, with the pause as its rest before, and its refined onset.
    pub next: Motion,
    pub on: usize,
}

impl Segmenter {
    /// Tolerances of the pointing test, from the settings.
    pub(super) fn tolerance(&self) -> PointingTolerance {
        PointingTolerance {
            factor: self.settings.pointing_factor,
            floor: self.settings.pointing_floor,
            cap: self.settings.bar_tolerance,
        }
    }

    /// A movement `m` refined to `on..=off`, whose final rest (`off..=until`, mean
    /// `end_rest`) is farther from the bar than `bar_tolerance`, that came to a pause on
    /// the bar on its way: the longest run of samples strictly inside it that are still on
    /// the centred window (every joint's slope within `still_sigmas`, speed below
    /// `offset_speed`, and that test resolves [`PAUSE_RESOLUTION`] of the peak speed), whose
    /// mean posture passes the pointing test and lies more than `onset_sigmas` from both
    /// the rest before and the final rest. The pause ends a pointing movement and starts
    /// the next one (a return): `None` when there is no such pause, or when `m` started
    /// on the bar (a return's slow start reads as a pause on the bar).
    pub(super) fn bar_pause(
        &self,
        m: &Motion,
        on: usize,
        off: usize,
        until: usize,
        end_rest: [f64; 2],
    ) -> Option<BarPause> {
        let sigma = self.sigma()?;
        let tol = self.tolerance();
        let final_rest: Vec<[f64; 2]> = self
            .buf
            .range(off - self.base..=until - self.base)
            .map(|s| s.q)
            .collect();
        if pointing_test(&self.target, &final_rest, sigma, &tol).is_none_or(|c| c.miss <= tol.cap)
            || posture_test(&self.target, m.rest_mean, m.rest_samples, sigma, &tol).passed()
        {
            return None;
        }
        let st = &self.settings;
        let paused = |g: usize| {
            let s = &self.buf[g - self.base];
            let resolution = st.still_sigmas * sigma[0].max(sigma[1]) / s.fit.sxx.sqrt();
            s.speed < st.offset_speed
                && resolution < PAUSE_RESOLUTION * m.peak
                && s.fit.slope_sigmas(sigma) < st.still_sigmas
                && posture_test(&self.target, s.fit.level, s.fit.n, sigma, &tol).passed()
                && s.fit.level_sigmas(m.rest_mean, m.rest_samples, sigma) > st.onset_sigmas
                && s.fit.level_sigmas(end_rest, final_rest.len(), sigma) > st.onset_sigmas
        };
        let (mut best, mut run): (Option<(usize, usize)>, Option<usize>) = (None, None);
        for g in on + 1..off {
            match (paused(g), run) {
                (true, None) => run = Some(g),
                (false, Some(a)) => {
                    if best.is_none_or(|(x, y)| y - x < g - 1 - a) {
                        best = Some((a, g - 1));
                    }
                    run = None;
                }
                _ => {}
            }
        }
        let (a, b) = best?;
        let pause: Vec<[f64; 2]> = self
            .buf
            .range(a - self.base..=b - self.base)
            .map(|s| s.q)
            .collect();
        let at = mean(&pause);
        if !posture_test(&self.target, at, pause.len(), sigma, &tol).passed() {
            return None;
        }
        let first = self
            .offset(m, on, b, at)
            .max(self.last_away(on, a, at, pause.len()))
            .clamp(on + 1, b);
        let next = Motion {
            detect: b,
            rest_mean: at,
            rest_samples: pause.len(),
            rest_first: a,
            ..*m
        };
        let second = self
            .onset(&next, until, Some(end_rest))
            .clamp(first + 1, off - 1);
        Some(BarPause {
            off: first,
            last: b,
            settled: self.buf[b - self.base].t - self.buf[a - self.base].t,
            next,
            on: second,
        })
    }
}
