# The person's cost weights, pooled over their pointing movements by the rioc node
# (one weight vector explaining every movement of the estimate). Published on
# ~/subject_weights after each pointing movement, also when it was excluded, so that
# consumers see why; reliable + transient local, depth 1 (a late joiner gets the latest).

# Stamp of the movement that triggered this update (its end).
std_msgs/Header header
uint32 estimate_id              # increments when a change or a reset starts a new estimate
uint32 movements_used           # movements in this estimate
# Segment ids (CostWeights.segment_id) of the movements pooled in this estimate.
uint32[] used_segment_ids
# Segment ids left out of this estimate (poor fit, failed, rejected, inconsistent).
uint32[] excluded_segment_ids
string[] excluded_reasons       # same order as excluded_segment_ids
# Cost term names (the seven terms of the arm DOC).
string[] cost_names
float64[] weights               # same order as cost_names, sum 1
# Standard deviation of each weight (Gauss-Newton covariance, scaled by the larger of the
# measured noise variance and the residual variance), same order as cost_names.
float64[] weight_std
float64[] covariance            # row-major, len(cost_names)^2
float64[] singular_values       # of the stacked Jacobian, largest first
# Largest / smallest singular value; NaN while nothing is pooled.
float64 condition
uint32 last_segment_id          # the movement that triggered this update
# F statistic of its consistency test against the pooled weights of the others (residual
# increase at the pooled weights over its own best fit, scaled by its own residual
# variance); NaN when it was not tested (first movement of an estimate, or excluded).
float64 last_consistency_statistic
# p-value of that statistic under "explained by the pooled weights"; NaN when not tested.
float64 last_consistency_p_value
# True when the triggering movement is consistent with the estimate (or not tested).
bool last_consistent
