/* rss6 controller: user trajectories of the platform pose y = [x, y, z, roll, pitch, yaw].
 *
 * Every trajectory starts at start_pose (normally the home pose) at t = 0 and is C2 there:
 * - HOLD: y = start_pose.
 * - CIRCLE: x = c_x + a sin(w t), y = c_y + a cos(w t), rest of c, with c = start_pose
 *   (the paper's circle). It starts at (c_x, c_y + a), not at c: a quintic blend
 *   s(t / blend_in_s) scales the offset from c, so the platform leaves c smoothly.
 * - HEAVE: z = c_z + h sin(w t), same blend-in.
 * - P2P: start_pose to target_pose over p2p_duration_s with the rest-to-rest quintic profile.
 * - WAYPOINTS: rest-to-rest quintic segments from start_pose through waypoint k, reached at
 *   waypoint_time_s[k]; held after the last one.
 * Pure functions of t: no state, no allocation.
 */
#ifndef RSS6_TRAJECTORY_H
#define RSS6_TRAJECTORY_H

#include <stddef.h>

#define RSS6_TRAJECTORY_MAX_WAYPOINTS 64

typedef enum rss6_trajectory_kind {
    RSS6_TRAJECTORY_HOLD = 0,
    RSS6_TRAJECTORY_CIRCLE = 1,
    RSS6_TRAJECTORY_HEAVE = 2,
    RSS6_TRAJECTORY_P2P = 3,
    RSS6_TRAJECTORY_WAYPOINTS = 4
} rss6_trajectory_kind;

typedef struct rss6_trajectory {
    rss6_trajectory_kind kind;
    double start_pose[6];            /* y at t = 0; circle and heave centre */
    double circle_amplitude_m;       /* a */
    double angular_frequency_rad_s;  /* w, circle and heave */
    double heave_amplitude_m;        /* h */
    double blend_in_s;               /* circle and heave: blend-in duration, 0 for none */
    double target_pose[6];           /* P2P goal */
    double p2p_duration_s;
    int n_waypoints;
    double waypoint_time_s[RSS6_TRAJECTORY_MAX_WAYPOINTS];   /* strictly increasing, > 0 */
    double waypoint_pose[RSS6_TRAJECTORY_MAX_WAYPOINTS][6];
} rss6_trajectory;

/* Kind from its lower-case name ("hold", "circle", "heave", "p2p", "waypoints"); -1 if none. */
int rss6_trajectory_kind_from_name(const char *name);

/* 0 if the trajectory is usable; otherwise 1 and a message naming the bad field. */
int rss6_trajectory_problem(const rss6_trajectory *trajectory, char *message, size_t size);

/* Pose, pose rate and pose acceleration at time t_s (t_s < 0 gives start_pose at rest). */
void rss6_trajectory_eval(const rss6_trajectory *trajectory, double t_s, double y[6],
                          double yd[6], double ydd[6]);

/* Read waypoints from a CSV file (file I/O, not for per-step use): one row per waypoint,
 * `t, x, y, z, roll, pitch, yaw` (s, m, rad). Blank lines, lines starting with '#' and one
 * header line (starting with a letter, before the first row) are skipped. Sets n_waypoints
 * and the arrays; 0 on success, otherwise 1 and a message naming the file and line. */
int rss6_trajectory_read_csv(rss6_trajectory *trajectory, const char *path, char *message,
                             size_t size);

#endif
