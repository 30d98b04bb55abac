/* User trajectories: see rss6/trajectory.h. */
#include "rss6/trajectory.h"

#include <ctype.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char *const KIND_NAMES[] = {"hold", "circle", "heave", "p2p", "waypoints"};

int rss6_trajectory_kind_from_name(const char *name)
{
    for (int kind = 0; kind < (int)(sizeof KIND_NAMES / sizeof KIND_NAMES[0]); ++kind) {
        if (name != NULL && strcmp(name, KIND_NAMES[kind]) == 0) {
            return kind;
        }
    }
    return -1;
}

/* Rest-to-rest quintic s(u) = 10u^3 - 15u^4 + 6u^5 on [0, 1] and its derivatives in u;
 * clamped to 0 / 1 outside. */
static void quintic(double u, double *s, double *ds, double *dds)
{
    if (u <= 0.0 || u >= 1.0) {
        *s = u <= 0.0 ? 0.0 : 1.0;
        *ds = 0.0;
        *dds = 0.0;
        return;
    }
    double u2 = u * u;
    *s = u2 * u * (10.0 + u * (-15.0 + 6.0 * u));
    *ds = 30.0 * u2 * (1.0 - u) * (1.0 - u);
    *dds = 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u);
}

/* y = from + s((t - t0) / T) (to - from), rest to rest. */
static void segment(const double from[6], const double to[6], double t0, double duration,
                    double t, double y[6], double yd[6], double ydd[6])
{
    double s, ds, dds;
    quintic((t - t0) / duration, &s, &ds, &dds);
    for (int j = 0; j < 6; ++j) {
        double delta = to[j] - from[j];
        y[j] = from[j] + s * delta;
        yd[j] = ds * delta / duration;
        ydd[j] = dds * delta / (duration * duration);
    }
}

/* Periodic offset p(t) from the centre for circle and heave, then blended in:
 * y = c + b(t) p(t), b the quintic over blend_in_s. */
static void periodic(const rss6_trajectory *tr, double t, double y[6], double yd[6],
                     double ydd[6])
{
    double p[6] = {0}, pd[6] = {0}, pdd[6] = {0};
    double w = tr->angular_frequency_rad_s;
    double sn = sin(w * t), cs = cos(w * t);
    if (tr->kind == RSS6_TRAJECTORY_CIRCLE) {
        double a = tr->circle_amplitude_m;
        p[0] = a * sn;
        pd[0] = a * w * cs;
        pdd[0] = -a * w * w * sn;
        p[1] = a * cs;
        pd[1] = -a * w * sn;
        pdd[1] = -a * w * w * cs;
    } else {
        double h = tr->heave_amplitude_m;
        p[2] = h * sn;
        pd[2] = h * w * cs;
        pdd[2] = -h * w * w * sn;
    }
    double b = 1.0, db = 0.0, ddb = 0.0;
    if (tr->blend_in_s > 0.0) {
        double ds, dds;
        quintic(t / tr->blend_in_s, &b, &ds, &dds);
        db = ds / tr->blend_in_s;
        ddb = dds / (tr->blend_in_s * tr->blend_in_s);
    }
    for (int j = 0; j < 6; ++j) {
        y[j] = tr->start_pose[j] + b * p[j];
        yd[j] = db * p[j] + b * pd[j];
        ydd[j] = ddb * p[j] + 2.0 * db * pd[j] + b * pdd[j];
    }
}

static void waypoints(const rss6_trajectory *tr, double t, double y[6], double yd[6],
                      double ydd[6])
{
    const double *from = tr->start_pose;
    double t0 = 0.0;
    for (int k = 0; k < tr->n_waypoints; ++k) {
        if (t < tr->waypoint_time_s[k]) {
            segment(from, tr->waypoint_pose[k], t0, tr->waypoint_time_s[k] - t0, t, y, yd, ydd);
            return;
        }
        from = tr->waypoint_pose[k];
        t0 = tr->waypoint_time_s[k];
    }
    segment(from, from, t0, 1.0, t, y, yd, ydd);
}

void rss6_trajectory_eval(const rss6_trajectory *trajectory, double t_s, double y[6],
                          double yd[6], double ydd[6])
{
    if (t_s < 0.0) {
        t_s = 0.0;
    }
    switch (trajectory->kind) {
    case RSS6_TRAJECTORY_CIRCLE:
    case RSS6_TRAJECTORY_HEAVE:
        periodic(trajectory, t_s, y, yd, ydd);
        break;
    case RSS6_TRAJECTORY_P2P:
        segment(trajectory->start_pose, trajectory->target_pose, 0.0,
                trajectory->p2p_duration_s, t_s, y, yd, ydd);
        break;
    case RSS6_TRAJECTORY_WAYPOINTS:
        waypoints(trajectory, t_s, y, yd, ydd);
        break;
    case RSS6_TRAJECTORY_HOLD:
    default:
        segment(trajectory->start_pose, trajectory->start_pose, 0.0, 1.0, t_s, y, yd, ydd);
        break;
    }
}

static int all_finite(const double *values, int n)
{
    for (int i = 0; i < n; ++i) {
        if (!isfinite(values[i])) {
            return 0;
        }
    }
    return 1;
}

int rss6_trajectory_problem(const rss6_trajectory *tr, char *message, size_t size)
{
    const char *problem = NULL;
    if (tr->kind < RSS6_TRAJECTORY_HOLD || tr->kind > RSS6_TRAJECTORY_WAYPOINTS) {
        problem = "kind: unknown trajectory kind";
    } else if (!all_finite(tr->start_pose, 6)) {
        problem = "start_pose: must be finite";
    } else if (!isfinite(tr->circle_amplitude_m) || tr->circle_amplitude_m < 0.0) {
        problem = "circle_amplitude: must be finite and >= 0";
    } else if (!isfinite(tr->heave_amplitude_m) || tr->heave_amplitude_m < 0.0) {
        problem = "heave_amplitude: must be finite and >= 0";
    } else if (!isfinite(tr->angular_frequency_rad_s)) {
        problem = "angular_frequency: must be finite";
    } else if (!isfinite(tr->blend_in_s) || tr->blend_in_s < 0.0) {
        problem = "blend_in_time: must be finite and >= 0";
    } else if (!all_finite(tr->target_pose, 6)) {
        problem = "p2p_target: must be finite";
    } else if (!(tr->p2p_duration_s > 0.0) || !isfinite(tr->p2p_duration_s)) {
        problem = "p2p_duration: must be positive and finite";
    } else if (tr->kind == RSS6_TRAJECTORY_WAYPOINTS && tr->n_waypoints < 1) {
        problem = "waypoint_file: a waypoints trajectory needs at least one waypoint";
    } else if (tr->n_waypoints < 0 || tr->n_waypoints > RSS6_TRAJECTORY_MAX_WAYPOINTS) {
        problem = "waypoint_file: too many waypoints";
    }
    for (int k = 0; problem == NULL && k < tr->n_waypoints; ++k) {
        double previous = k == 0 ? 0.0 : tr->waypoint_time_s[k - 1];
        if (!all_finite(tr->waypoint_pose[k], 6) || !isfinite(tr->waypoint_time_s[k])) {
            problem = "waypoint_file: a waypoint is not finite";
        } else if (!(tr->waypoint_time_s[k] > previous)) {
            problem = "waypoint_file: waypoint times must be > 0 and strictly increasing";
        }
    }
    if (problem != NULL && size > 0) {
        snprintf(message, size, "controller.trajectory.%s", problem);
    }
    return problem != NULL;
}

int rss6_trajectory_read_csv(rss6_trajectory *tr, const char *path, char *message,
                             size_t size)
{
    FILE *file = fopen(path, "r");
    if (file == NULL) {
        snprintf(message, size, "%s: cannot open waypoint file", path);
        return 1;
    }
    char line[1024];
    int line_number = 0, n = 0, failed = 0, seen_header = 0;
    while (!failed && fgets(line, sizeof line, file) != NULL) {
        ++line_number;
        const char *cursor = line;
        while (isspace((unsigned char)*cursor)) {
            ++cursor;
        }
        if (*cursor == '\0' || *cursor == '#') {
            continue;
        }
        if (isalpha((unsigned char)*cursor) && !seen_header && n == 0) {
            seen_header = 1;
            continue;
        }
        if (n == RSS6_TRAJECTORY_MAX_WAYPOINTS) {
            snprintf(message, size, "%s:%d: more than %d waypoints", path, line_number,
                     RSS6_TRAJECTORY_MAX_WAYPOINTS);
            failed = 1;
            break;
        }
        double row[7];
        for (int column = 0; column < 7 && !failed; ++column) {
            char *end;
            row[column] = strtod(cursor, &end);
            while (isspace((unsigned char)*end)) {
                ++end;
            }
            int separator_ok = column < 6 ? *end == ',' : *end == '\0';
            if (end == cursor || !separator_ok || !isfinite(row[column])) {
                snprintf(message, size, "%s:%d: expected 7 finite numbers t,x,y,z,roll,pitch,yaw",
                         path, line_number);
                failed = 1;
            }
            cursor = end + (column < 6);
        }
        if (!failed) {
            tr->waypoint_time_s[n] = row[0];
            memcpy(tr->waypoint_pose[n], row + 1, sizeof tr->waypoint_pose[n]);
            ++n;
        }
    }
    fclose(file);
    if (!failed) {
        tr->n_waypoints = n;
    }
    return failed;
}
