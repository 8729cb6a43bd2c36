//! The approach to the bar: whether a movement that comes to rest short of the bar has
//! only paused on its way there (a slow slide along the bar, a corrective movement), so
//! that the motion after the stop is the same movement and not the next one.

use super::close::Motion;
use super::segmenter::Segmenter;
use super::speed::line_fit;
use super::verdict::{posture_test, CAP_MARGIN_SIGMAS};

/// A movement that stopped on the other side of the bar from where it started paused at
/// the bar only if a window there is this fraction of `still_sigmas` still: a slow DOC
/// movement that crosses the bar at 0.1 rad/s, overshoots by 5-6 mm and comes back reads as
/// still to the window test at 0.2-0.3 deg noise (bench sessions 11000190, 13000100), while a
/// pointing movement that rests on the bar before a return the speed did not separate
/// does not move there at all (2000056: the full test would miss it).
const CROSSING_STILL_FRACTION: f64 = 0.5;

impl Segmenter {
    /// Whether the movement `m` stopped short of the bar in the still run `from..=to`
    /// (global indices) and is still on its way there. All of:
    /// - it did not start on the bar (a return leaves the bar: its stop is its end);
    /// - the mean posture of the run's first half fails the pointing test by less than
    ///   `bar_tolerance` (the run's end may hold the slow start of the next movement);
    /// - it did not pause nearer the bar before the stop (a movement that reached the bar
    ///   and then stopped away from it is a pointing movement and a return the speed did
    ///   not separate). When it stopped on the other side of the bar from where it started
    ///   (it crossed the bar and overshot), only a pause [`CROSSING_STILL_FRACTION`] times
    ///   as still counts: passing the bar slowly is no pause.
    pub(super) fn stopped_short(&self, m: &Motion, from: usize, to: usize) -> bool {
        let Some(sigma) = self.sigma() else {
            return false;
        };
        let start = self.start_check(m, sigma);
        if start.passed() {
            return false;
        }
        let tol = self.tolerance();
        let half = from + (to - from) / 2;
        let stop = posture_test(
            &self.target,
            self.mean_posture(from, half),
            half + 1 - from,
            sigma,
            &tol,
        );
        if stop.passed() || stop.miss >= tol.cap {
            return false;
        }
        let bar = self.target.bar_x;
        let crossed = (start.x_end - bar) * (stop.x_end - bar) < 0.0;
        let still = if crossed {
            CROSSING_STILL_FRACTION * self.settings.still_sigmas
        } else {
            self.settings.still_sigmas
        };
        !self.paused_nearer(m.detect, from, stop.miss - stop.tolerance, sigma, still)
    }

    /// Whether the movement paused nearer the bar before `to` than `bound` (by more than
    /// [`CAP_MARGIN_SIGMAS`] of the fingertip noise): some 150 ms window
    /// ([`Segmenter::windows`]) around a sample of `from..to` (global indices) has its mean
    /// fingertip that near and a line whose joint slopes are within `still` standard
    /// deviations. Passing the bar at speed is no pause.
    fn paused_nearer(
        &self,
        from: usize,
        to: usize,
        bound: f64,
        sigma: [f64; 2],
        still: f64,
    ) -> bool {
        let tol = self.tolerance();
        if to <= from {
            return false;
        }
        for (g, a, b) in self.windows(from, to - 1) {
            let c = posture_test(
                &self.target,
                self.mean_posture(a, b),
                b - a + 1,
                sigma,
                &tol,
            );
            if c.miss + CAP_MARGIN_SIGMAS * c.sigma_x >= bound {
                continue;
            }
            let line = line_fit(
                &self.buf,
                a - self.base,
                b - self.base,
                self.buf[g - self.base].t,
            );
            if line.slope_sigmas(sigma) < still {
                return true;
            }
        }
        false
    }
}
