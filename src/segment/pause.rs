//! A pause inside a detected movement: a pointing movement and the return after it (or a
//! return and the pointing movement after it), detected as one when the arm paused too
//! briefly for the movement to close.

use super::close::Motion;
use super::refine::mean;
use super::refine::FinalRest;
use super::segmenter::Segmenter;
use super::verdict::{pointing_test, posture_test};

/// A pause must be told from motion at this fraction of the movement's peak speed: with
/// more noise (or a slower movement) the centred window cannot see a pause.
const PAUSE_RESOLUTION: f64 = 0.2;

/// Where a detected movement splits at a pause.
#[derive(Debug, Clone, Copy)]
pub(super) struct PauseSplit {
    /// Refined onset and offset of the first movement (global indices).
    pub first_on: usize,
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
    /// A movement `m` refined to `on..=off` (final rest `off..=until`, mean `end_rest`)
    /// that is two movements with a pause between, which came to rest too briefly for the
    /// movement to close: either it starts off the bar, does not end on it (fails the
    /// pointing test: a return may end within `bar_tolerance`, only farther than the
    /// noise allows) and paused on the bar on its way (a pointing movement and its return),
    /// or it starts on the bar, ends on it and paused farther from it than
    /// `bar_tolerance` (a return and the next pointing movement). The pause is the longest
    /// run of samples strictly inside the movement that are still on the centred window
    /// (every joint's slope within `still_sigmas`, speed below `offset_speed`, and that test
    /// resolves [`PAUSE_RESOLUTION`] of the peak speed), on the bar (or off it), more than
    /// `onset_sigmas` from both the rest before and the final rest. `None` when there is no
    /// such pause.
    pub(super) fn pause_split(
        &self,
        m: &Motion,
        on: usize,
        off: usize,
        until: usize,
        end_rest: [f64; 2],
    ) -> Option<PauseSplit> {
        let sigma = self.sigma()?;
        let tol = self.tolerance();
        let final_rest = self.postures(off, until);
        let end = pointing_test(&self.target, &final_rest, sigma, &tol)?;
        let from_bar =
            posture_test(&self.target, m.rest_mean, m.rest_samples, sigma, &tol).passed();
        // Pointing then return: the pause is on the bar; return then pointing: off it.
        let on_bar = match (from_bar, end.passed()) {
            (false, false) => true,
            (true, true) => false,
            _ => return None,
        };
        let placed = |level: [f64; 2], n: usize| {
            let c = posture_test(&self.target, level, n, sigma, &tol);
            if on_bar {
                c.passed()
            } else {
                c.miss > tol.cap
            }
        };
        let st = &self.settings;
        let paused = |g: usize| {
            let s = &self.buf[g - self.base];
            let resolution = st.still_sigmas * sigma[0].max(sigma[1]) / s.fit.sxx.sqrt();
            s.speed < st.offset_speed
                && resolution < PAUSE_RESOLUTION * m.peak
                && s.fit.slope_sigmas(sigma) < st.still_sigmas
                && placed(s.fit.level, s.fit.n)
                && s.fit.level_sigmas(m.rest_mean, m.rest_samples, sigma) > st.onset_sigmas
                && s.fit.level_sigmas(end_rest, final_rest.len(), sigma) > st.onset_sigmas
        };
        let (mut best, mut run): (Option<(usize, usize)>, Option<usize>) = (None, None);
        // From the detection on: the onset refined over both movements may skip a small
        // first one.
        for g in m.detect.max(on) + 1..off {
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
        let pause = self.postures(a, b);
        let at = mean(&pause);
        if !placed(at, pause.len()) {
            return None;
        }
        let first_on = self.onset(m, b, Some(at));
        let rest = FinalRest {
            from: a,
            mean: at,
            samples: pause.len(),
        };
        let first = self.offset(m, first_on, b, &rest).clamp(first_on + 1, b);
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
        Some(PauseSplit {
            first_on,
            off: first,
            last: b,
            settled: self.buf[b - self.base].t - self.buf[a - self.base].t,
            next,
            on: second,
        })
    }
}
