# A grasp and what graspmatch says of it.

# The gripper pose in the planning frame. The gripper frame is graspmatch's (INTERFACE.md):
# origin at the centre of the closing region, +x the approach direction (palm towards
# fingertips), +y the closing axis, +z = x × y.
geometry_msgs/PoseStamped pose

# The score in [0, 1], by the database's score rule (a calibrated probability of holding,
# the graspable feature score, or its mean with the baseline).
float64 score

# The database-free baseline's score of the same grid, in [0, 1].
float64 baseline

# What the score rests on: matched, no_match, all_unknown or collides.
string status

# Share of the grid's cells the sensor observed, in [0, 1].
float64 known_fraction

# Database neighbours the score rests on.
uint32 neighbours
