/* rss6 controller: the force monitor's state machine (SPEC section 3 item 8).
 *
 * Input each control period: the estimated wrench w_e (generalised, [F; m]) and whether the
 * compliant deviation has returned to rest. A force is *present* when |F| or |m| exceed their
 * on-threshold, and stays present until both fall below their (lower) off-threshold
 * (hysteresis). Then:
 *   TRACKING       --present for detect_s-------------------------> COLLISION_STOP (halt)
 *   COLLISION_STOP --still present collision_window_s after onset--> COMPLIANT
 *   COLLISION_STOP --absent for resume_s (it was a collision)------> TRACKING
 *   COMPLIANT      --absent for release_s-------------------------> RECOVERING
 *   RECOVERING     --present again--------------------------------> COMPLIANT
 *   RECOVERING     --deviation back at rest-----------------------> TRACKING
 *   any            --rss6_monitor_fault---------------------------> FAULT (latched)
 * For startup_s after a reset no force is registered: the servos are still loading up
 * (the currents start from 0, so the estimate first shows the robot's weight).
 * Durations are counted in whole control periods (rounded up).
 */
#ifndef RSS6_MONITOR_H
#define RSS6_MONITOR_H

#include <stddef.h>

typedef enum rss6_mode {
    RSS6_MODE_TRACKING = 0,
    RSS6_MODE_COLLISION_STOP = 1,
    RSS6_MODE_COMPLIANT = 2,
    RSS6_MODE_RECOVERING = 3,
    RSS6_MODE_FAULT = 4
} rss6_mode;

typedef struct rss6_monitor_config {
    double force_on_N, force_off_N;      /* |F| thresholds, off < on */
    double moment_on_Nm, moment_off_Nm;  /* |m| thresholds, off < on */
    double detect_s;                     /* debounce before a stop */
    double collision_window_s;           /* onset to COMPLIANT if the force persists */
    double release_s;                    /* absent this long in COMPLIANT -> RECOVERING */
    double resume_s;                     /* absent this long after a collision -> TRACKING */
    double startup_s;                    /* forces are ignored this long after a reset */
    double period_s;                     /* control period */
} rss6_monitor_config;

/* Durations in periods, derived once. */
typedef struct rss6_monitor {
    rss6_monitor_config config;
    long detect_ticks, window_ticks, release_ticks, resume_ticks, startup_ticks;
} rss6_monitor;

typedef struct rss6_monitor_state {
    rss6_mode mode;
    int force_present;   /* hysteresis state */
    long present_ticks;  /* consecutive periods with the force present (from its onset) */
    long absent_ticks;   /* consecutive periods with the force absent */
    long elapsed_ticks;  /* periods since the reset, counted up to startup_ticks */
} rss6_monitor_state;

/* 0 on success; 1 and a message naming the bad parameter otherwise (non-positive
 * thresholds or period, off >= on, negative durations, collision_window_s < detect_s). */
int rss6_monitor_init(rss6_monitor *monitor, const rss6_monitor_config *config,
                      char *message, size_t size);

void rss6_monitor_reset(rss6_monitor_state *state);

/* One period: update with the wrench estimate; returns the new mode. */
rss6_mode rss6_monitor_update(const rss6_monitor *monitor, rss6_monitor_state *state,
                              const double wrench[6], int deviation_at_rest);

/* Latch FAULT. */
void rss6_monitor_fault(rss6_monitor_state *state);

/* Upper-case mode name ("TRACKING", ...). */
const char *rss6_mode_name(rss6_mode mode);

#endif
