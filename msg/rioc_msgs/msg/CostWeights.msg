# Cost weights identified for one detected movement segment by the rioc node.
# One message per detected segment, whatever its status.

uint8 STATUS_CONVERGED=0
uint8 STATUS_MAX_ITERATIONS=1
uint8 STATUS_FAILED=2
uint8 STATUS_REJECTED=3

std_msgs/Header header
# Segment number, counted from 0 since the node started.
uint32 segment_id
# Onset and offset of the movement (stamps of the joint states).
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
