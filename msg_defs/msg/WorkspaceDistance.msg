# Signed translational distance from the platform to the boundary of the
# workspace (wrench-closure or wrench-feasible, see `workspace`) at the
# platform's current orientation.
# Published on `workspace_distance` by cdpr_workspace_node.

# Kinds of workspace.
uint8 WORKSPACE_CLOSURE = 0
uint8 WORKSPACE_FEASIBLE = 1

# Stamp copied from the pose this message answers; frame_id is the node's
# `frame_id` parameter (the frame of the anchors).
std_msgs/Header header

# Which workspace the distance refers to (WORKSPACE_CLOSURE or WORKSPACE_FEASIBLE).
uint8 workspace

# Signed distance in metres: positive inside the workspace, negative outside.
# Never larger than the true signed distance: inside a certified lower bound of
# the margin (safe to use as one), outside minus the distance to a verified
# boundary point.
float64 distance

# The other bound of the true signed distance: inside the distance to a
# verified boundary point (`nearest`), outside minus a certified lower bound of
# the distance to the workspace.  distance <= true signed distance <= distance_upper.
float64 distance_upper

# True when the platform position is wrench-closure (inside).
bool inside

# Nearest point of the workspace boundary, in header.frame_id (metres).
geometry_msgs/Point nearest

# Unit vector from the platform position towards `nearest` (zero when the
# platform lies on the boundary).
geometry_msgs/Vector3 direction

# False when no valid workspace model exists for this orientation (for example
# the workspace is empty): then `distance` is not a safety margin.
bool model_valid

# True when the answered pose is older than the node's `pose_timeout_s`; the
# values describe that old pose, not the platform now.
bool stale

# Seconds between the pose stamp and the moment this message was computed.
float64 pose_age

# Changes every time the polynomial coefficients are recomputed (orientation
# change or new robot file); equal values mean the same model answered.
uint32 model_generation
