/* Native benchmark of the controller core's force monitor.
 *
 * usage: rss6_bench_core STATE_FILE ITERATIONS [plain|friction|observer]
 * STATE_FILE holds a raw rss6_model followed by 30 doubles: crank angles q_a, crank rates
 * qd_a, pose acceleration, measured drive torques, pose guess, then 13: the drives' Coulomb
 * and viscous friction and the friction's speed scale (written by cosim/bench/core.py).
 * `friction` adds the friction torques to the expected torques; `observer` also runs the
 * momentum observer's update after each force monitor (with no pose acceleration, as the
 * cascade does for it).
 * The loop moves the crank angles along sinusoids of 0.02 rad amplitude, up to 1e-3 rad per
 * sample (a 500 Hz controller on a robot moving at 0.5 rad/s at the cranks), and warm-starts
 * each forward kinematics from the previous pose. Prints one line:
 * "iterations <n> seconds <wall s> cpu_seconds <cpu s> fk_iterations_mean <m> checksum <c>".
 */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "rss6/estimation.h"
#include "rss6/model.h"

static double seconds(clockid_t clock)
{
    struct timespec now;
    clock_gettime(clock, &now);
    return (double)now.tv_sec + 1e-9 * (double)now.tv_nsec;
}

int main(int argc, char **argv)
{
    if (argc != 3 && argc != 4) {
        fprintf(stderr, "usage: %s STATE_FILE ITERATIONS [plain|friction|observer]\n",
                argv[0]);
        return 2;
    }
    const char *variant = argc == 4 ? argv[3] : "plain";
    int with_friction = strcmp(variant, "friction") == 0 || strcmp(variant, "observer") == 0;
    int with_observer = strcmp(variant, "observer") == 0;
    if (!with_friction && strcmp(variant, "plain") != 0) {
        fprintf(stderr, "%s: variant '%s' is not plain, friction or observer\n", argv[0],
                variant);
        return 2;
    }
    long iterations = strtol(argv[2], NULL, 10);
    FILE *file = fopen(argv[1], "rb");
    if (file == NULL || iterations <= 0) {
        fprintf(stderr, "%s: cannot read %s or bad iteration count %s\n", argv[0], argv[1],
                argv[2]);
        return 2;
    }
    static rss6_model model;
    static rss6_data data;
    double state[43];
    size_t read_model = fread(&model, sizeof model, 1, file);
    size_t read_state = fread(state, sizeof state, 1, file);
    fclose(file);
    if (read_model != 1 || read_state != 1) {
        fprintf(stderr, "%s: %s is not a model plus 43 doubles\n", argv[0], argv[1]);
        return 2;
    }
    rss6_drive_friction friction;
    memcpy(friction.coulomb_Nm, &state[30], sizeof friction.coulomb_Nm);
    memcpy(friction.viscous_Nms, &state[36], sizeof friction.viscous_Nms);
    friction.speed_scale_rad_s = state[42];
    rss6_momentum_observer observer;
    if (rss6_momentum_observer_reset(&observer, 100.0, 0.002) != RSS6_OK) {
        return 2;
    }
    static const double NO_ACCELERATION[6] = {0};
    double observed[6];
    const double *q_a0 = &state[0], *qd_a = &state[6], *ydd = &state[12];
    const double *tau_actual = &state[18];
    double guess[6], q_a[6];
    for (int i = 0; i < 6; ++i) {
        guess[i] = state[24 + i];
    }
    rss6_data_init(&data);
    rss6_force_monitor_result result;
    double checksum = 0.0, fk_total = 0.0;
    double wall_start = seconds(CLOCK_MONOTONIC), cpu_start = seconds(CLOCK_PROCESS_CPUTIME_ID);
    for (long k = 0; k < iterations; ++k) {
        for (int i = 0; i < 6; ++i) {
            q_a[i] = q_a0[i] + 0.02 * sin(0.05 * (double)k + i);
        }
        rss6_status status = rss6_force_monitor(&model, &data, q_a, qd_a,
                                                with_observer ? NO_ACCELERATION : ydd,
                                                tau_actual, guess,
                                                with_friction ? &friction : NULL, &result);
        if (status == RSS6_OK && with_observer) {
            status = rss6_momentum_observer_update(&model, &data, &observer, &result, observed);
            result.wrench[0] = observed[0];
        }
        if (status != RSS6_OK) {
            fprintf(stderr, "%s: iteration %ld: %s\n", argv[0], k, rss6_status_name(status));
            return 1;
        }
        for (int i = 0; i < 6; ++i) {
            guess[i] = result.pose[i];
        }
        checksum += result.wrench[0];
        fk_total += result.fk_iterations;
    }
    double wall = seconds(CLOCK_MONOTONIC) - wall_start;
    double cpu = seconds(CLOCK_PROCESS_CPUTIME_ID) - cpu_start;
    printf("iterations %ld seconds %.9g cpu_seconds %.9g fk_iterations_mean %.6g checksum %.17g\n",
           iterations, wall, cpu, fk_total / (double)iterations, checksum);
    return 0;
}
