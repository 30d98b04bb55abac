"""`rss6 identify`: identification of the robot's base inertial parameters, the drives'
friction and the current-sense offsets through the loop (docs/identify.md)."""
