//! A pause inside a detected movement: a pointing movement and the return after it (or a
//! return and the pointing movement after it), detected as one when the arm paused too
//! briefly for the movement to close.

use super::close::Motion;
use super::refine::{mean, FinalRest};
use super::segmenter::Segmenter;
use super::speed::line_fit;
use super::verdict::{pointing_test, posture_test, CAP_MARGIN_SIGMAS};

/// A pause must be told from motion at this fraction of the movement's peak speed: with
/// more noise (or a slower movement) the centred window cannot see a pause.
const PAUSE_RESOLUTION: f64 = 0.2;

/// Half the length of the window (s) whose mean posture is the pause of a return and the
/// next pointing movement when the speed cannot resolve it: half the shortest pause the
/// segmenter must separate (150 ms).
const EXCURSION_HALF: f64 = 0.075;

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
    /// pointing test: a return may end within `bar_tolerance`, only farther than the noise
    /// allows) and paused on the bar on its way (a pointing movement and its return), or it
    /// starts on the bar, ends on it and paused off it (failing the pointing test: a return
    /// ending 1-1.5 cm from the bar, and the next pointing movement). The pause is the
    /// longest run of samples strictly inside the movement that are still on the centred
    /// window (every joint's slope within `still_sigmas`, speed below `offset_speed`, and
    /// that test resolves [`PAUSE_RESOLUTION`] of the peak speed), on the bar (or off it),
    /// more than `onset_sigmas` from both the rest before and the final rest. When no
    /// sample passes and the movement starts and ends on the bar, the pause is where it was
    /// still farther off the bar than `bar_tolerance` ([`Self::turn_off_bar`]): at more
    /// noise the speed cannot resolve a short pause, a line through 150 ms of positions
    /// can. `None` when there is no such pause.
    pub(super) fn pause_split(
        &self,
        m: &Motion,
        off: usize,
        until: usize,
        end_rest: [f64; 2],
    ) -> Option<PauseSplit> {
        let sigma = self.sigma()?;
        let tol = self.tolerance();
        let final_rest = self.postures(off, until);
        let end = pointing_test(&self.target, &final_rest, sigma, &tol)?;
        let from_bar = self.start_check(m, sigma).passed();
        // Pointing then return: the pause is on the bar; return then pointing: off it.
        let on_bar = match (from_bar, end.passed()) {
            (false, false) => true,
            (true, true) => false,
            _ => return None,
        };
        let placed = |level: [f64; 2], n: usize| {
            let c = posture_test(&self.target, level, n, sigma, &tol);
            c.passed() == on_bar
        };
        let st = &self.settings;
        let paused = |g: usize| {
            let s = &self.buf[g - self.base];
            s.speed < st.offset_speed
                && self.resolution(g, sigma) < PAUSE_RESOLUTION * m.peak
                && s.fit.slope_sigmas(sigma) < st.still_sigmas
                && placed(s.fit.level, s.fit.n)
                && s.fit.level_sigmas(m.rest_mean, m.rest_samples, sigma) > st.onset_sigmas
                && s.fit.level_sigmas(end_rest, final_rest.len(), sigma) > st.onset_sigmas
        };
        let (mut best, mut run): (Option<(usize, usize)>, Option<usize>) = (None, None);
        // From the detection on, not from the refined onset: refined over both movements, it
        // may skip a small first one and land after the pause (bench session 9000079).
        for g in m.detect + 1..off {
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
        // A return and the next pointing movement whose pause the speed cannot resolve
        // (more noise, a slower return): the arm stopped (or turned back) off the bar.
        let (a, b) = match best {
            Some(run) => run,
            None if !on_bar => self.turn_off_bar(m.detect + 1, off - 1, sigma)?,
            None => return None,
        };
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

    /// Where a movement starting and ending on the bar stopped or turned back off the bar:
    /// of the windows of samples `a..=b` within [`EXCURSION_HALF`] of one sample of
    /// `from..=to` (global indices) whose mean posture is off the bar by more than
    /// `bar_tolerance` plus [`CAP_MARGIN_SIGMAS`] of its fingertip noise, the one whose line
    /// has the smallest largest joint slope (in standard deviations), when that is within
    /// `still_sigmas`: a single movement that bulges away from the bar is still moving
    /// there.
    fn turn_off_bar(&self, from: usize, to: usize, sigma: [f64; 2]) -> Option<(usize, usize)> {
        let t = |g: usize| self.buf[g - self.base].t;
        let tol = self.tolerance();
        let mut best: Option<(f64, usize, usize)> = None;
        for (g, a, b) in self.windows(from, to) {
            let at = self.mean_posture(a, b);
            let c = posture_test(&self.target, at, b - a + 1, sigma, &tol);
            if c.miss - CAP_MARGIN_SIGMAS * c.sigma_x <= tol.cap {
                continue;
            }
            let line = line_fit(&self.buf, a - self.base, b - self.base, t(g));
            let moving = line.slope_sigmas(sigma);
            if best.is_none_or(|(least, ..)| moving < least) {
                best = Some((moving, a, b));
            }
        }
        best.filter(|&(moving, ..)| moving < self.settings.still_sigmas)
            .map(|(_, a, b)| (a, b))
    }

    /// For every sample `g` of `from..=to` (global indices), the samples `a..=b` of
    /// `from..=to` within [`EXCURSION_HALF`] of it: `(g, a, b)`.
    pub(super) fn windows(
        &self,
        from: usize,
        to: usize,
    ) -> impl Iterator<Item = (usize, usize, usize)> + '_ {
        let t = move |g: usize| self.buf[g - self.base].t;
        let (mut a, mut b) = (from, from);
        (from..=to).map(move |g| {
            while t(g) - t(a) > EXCURSION_HALF {
                a += 1;
            }
            while b < to && t(b + 1) - t(g) <= EXCURSION_HALF {
                b += 1;
            }
            (g, a, b)
        })
    }
}
