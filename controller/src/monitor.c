/* Force monitor state machine: see rss6/monitor.h. */
#include "rss6/monitor.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

static long duration_ticks(double duration_s, double period_s)
{
    /* Whole periods, rounded up; a relative slack keeps 0.05 / 0.002 at 25, not 26. */
    return (long)ceil(duration_s / period_s - 1e-9);
}

int rss6_monitor_init(rss6_monitor *monitor, const rss6_monitor_config *c, char *message,
                      size_t size)
{
    const char *problem = NULL;
    const double durations[5] = {c->detect_s, c->collision_window_s, c->release_s, c->resume_s,
                                 c->startup_s};
    int durations_ok = 1;
    for (int i = 0; i < 5; ++i) {
        durations_ok = durations_ok && isfinite(durations[i]) && durations[i] >= 0.0;
    }
    if (!(c->period_s > 0.0) || !isfinite(c->period_s)) {
        problem = "bus.control_period_s: must be positive and finite";
    } else if (!(c->force_off_N > 0.0) || !isfinite(c->force_on_N)) {
        problem = "controller.monitor.force_threshold_off: must be positive";
    } else if (!(c->force_on_N > c->force_off_N)) {
        problem = "controller.monitor.force_threshold_on: must exceed force_threshold_off";
    } else if (!(c->moment_off_Nm > 0.0) || !isfinite(c->moment_on_Nm)) {
        problem = "controller.monitor.moment_threshold_off: must be positive";
    } else if (!(c->moment_on_Nm > c->moment_off_Nm)) {
        problem = "controller.monitor.moment_threshold_on: must exceed moment_threshold_off";
    } else if (!durations_ok) {
        problem = "controller.monitor: detect_time, collision_window, release_time, "
                  "resume_time and startup_time must be finite and >= 0";
    } else if (!(c->collision_window_s > c->detect_s)) {
        problem = "controller.monitor.collision_window: must exceed detect_time";
    }
    if (problem != NULL) {
        snprintf(message, size, "%s", problem);
        return 1;
    }
    monitor->config = *c;
    monitor->detect_ticks = duration_ticks(c->detect_s, c->period_s);
    monitor->window_ticks = duration_ticks(c->collision_window_s, c->period_s);
    monitor->release_ticks = duration_ticks(c->release_s, c->period_s);
    monitor->resume_ticks = duration_ticks(c->resume_s, c->period_s);
    monitor->startup_ticks = duration_ticks(c->startup_s, c->period_s);
    if (monitor->detect_ticks < 1) {
        monitor->detect_ticks = 1;
    }
    return 0;
}

void rss6_monitor_reset(rss6_monitor_state *state)
{
    memset(state, 0, sizeof *state);
    state->mode = RSS6_MODE_TRACKING;
}

void rss6_monitor_fault(rss6_monitor_state *state)
{
    state->mode = RSS6_MODE_FAULT;
}

/* Hysteresis: on above the on-thresholds, off below both off-thresholds. */
static int force_present(const rss6_monitor_config *c, int was_present, const double w[6])
{
    double force = sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
    double moment = sqrt(w[3] * w[3] + w[4] * w[4] + w[5] * w[5]);
    if (was_present) {
        return force > c->force_off_N || moment > c->moment_off_Nm;
    }
    return force > c->force_on_N || moment > c->moment_on_Nm;
}

static void enter(rss6_monitor_state *state, rss6_mode mode)
{
    state->mode = mode;
    state->present_ticks = 0;
    state->absent_ticks = 0;
}

rss6_mode rss6_monitor_update(const rss6_monitor *monitor, rss6_monitor_state *state,
                              const double wrench[6], int deviation_at_rest)
{
    if (state->mode == RSS6_MODE_FAULT) {
        return state->mode;
    }
    if (state->elapsed_ticks < monitor->startup_ticks) {
        ++state->elapsed_ticks;
        return state->mode;
    }
    state->force_present = force_present(&monitor->config, state->force_present, wrench);
    if (state->force_present) {
        ++state->present_ticks;
        state->absent_ticks = 0;
    } else {
        ++state->absent_ticks;
        state->present_ticks = 0;
    }
    switch (state->mode) {
    case RSS6_MODE_TRACKING:
        if (state->present_ticks >= monitor->detect_ticks) {
            state->mode = RSS6_MODE_COLLISION_STOP; /* present_ticks keeps counting from onset */
        }
        break;
    case RSS6_MODE_COLLISION_STOP:
        if (state->force_present && state->present_ticks >= monitor->window_ticks) {
            enter(state, RSS6_MODE_COMPLIANT);
        } else if (state->absent_ticks >= monitor->resume_ticks) {
            /* back to the pose held before the stop first (at once if it is there) */
            enter(state, RSS6_MODE_RECOVERING);
        }
        break;
    case RSS6_MODE_COMPLIANT:
        if (state->absent_ticks >= monitor->release_ticks) {
            enter(state, RSS6_MODE_RECOVERING);
        }
        break;
    case RSS6_MODE_RECOVERING:
        if (state->force_present) {
            enter(state, RSS6_MODE_COMPLIANT);
        } else if (deviation_at_rest) {
            enter(state, RSS6_MODE_TRACKING);
        }
        break;
    case RSS6_MODE_FAULT:
        break;
    }
    return state->mode;
}

const char *rss6_mode_name(rss6_mode mode)
{
    static const char *const NAMES[] = {"TRACKING", "COLLISION_STOP", "COMPLIANT",
                                        "RECOVERING", "FAULT"};
    return mode >= RSS6_MODE_TRACKING && mode <= RSS6_MODE_FAULT ? NAMES[mode] : "UNKNOWN";
}
