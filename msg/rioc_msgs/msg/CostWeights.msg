# Cost weights identified for one detected movement segment by the rioc node.
# One message per detected segment, whatever its status.

# Statuses. When several apply, the message carries the first of: REJECTED, FAILED,
# POOR_FIT, then STALLED or MAX_ITERATIONS, then CONVERGED.
# The outer loop met its convergence test and the fit is not poor.
uint8 STATUS_CONVERGED=0
# The outer loop stopped on its iteration, DOC-solve or wall-time budget.
uint8 STATUS_MAX_ITERATIONS=1
# A numerical failure (DOC not solved, singular system) prevented the identification.
uint8 STATUS_FAILED=2
# Not a pointing movement, or not identified (queue full, shutdown); reason says which.
uint8 STATUS_REJECTED=3
# Identified, but the model does not explain this movement: the RMSE is above both the
# noise bound and the model-error allowance (fit.model_tolerance_deg); weights are given.
uint8 STATUS_POOR_FIT=4
# The outer loop stopped without meeting its convergence test (e.g. a run of rejected
# steps); weights are given.
uint8 STATUS_STALLED=5

std_msgs/Header header
# Segment number, counted from 0 since the node started.
uint32 segment_id
# Onset and offset of the movement (stream time): the boundary fits' times, within half a
# sampling interval of the movement's first and last joint states (between two at low rates).
builtin_interfaces/Time segment_start
builtin_interfaces/Time segment_end
# Cost term names, and their identified weights (same order, weights sum to 1; empty when rejected).
string[] cost_names
float64[] weights
# Standard deviation of each weight (Gauss-Newton covariance), same order.
float64[] weight_std
# Joint-angle RMSE between reconstruction and observation, degrees; NaN when not available.
float64 rmse_deg
# One of the STATUS_* constants.
uint8 status
# Human-readable reason for the status.
string reason
# Number of direct optimal control problems solved.
uint32 doc_solves
# Wall-clock time of the identification, seconds.
float64 solve_time_s
# Identification method: "rioc" or "bilevel".
string method
# Singular values of the Riemannian Jacobian dq/dgamma at the solution, largest first
# (identifiability of the weights).
float64[] singular_values
# Joint-angle noise standard deviation per joint, degrees, in the order of the node's
# segmenter.joint_names (the joint_names of /rioc/reconstruction); measured from rests, else
# estimated from the fit residual (the reason says so); empty when not available.
float64[] noise_deg
# True when the residual is explained by the noise alone: sum r^2 / noise^2 at most the
# chi-square quantile (level fit.noise_level, default 0.999) for residuals minus free
# parameters degrees of freedom. False when not, or not available (fit_ratio NaN).
bool within_noise
# RMSE / noise; NaN when not available.
float64 fit_ratio
# True when this movement continues the segment before it (segment_id - 1, published
# rejected because it had not come to rest on the bar): the two were one movement, and this
# message covers it from that segment's onset.
bool continues_previous
