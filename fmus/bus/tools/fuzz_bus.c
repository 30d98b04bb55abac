/*
 * fuzz_bus.c: the host end (bus_model) against the simulated servos (bus_sim) under random
 * configurations, registers and fault rates. Build with -fsanitize=address,undefined
 * (tests/test_bus_fmu.py does). Usage: fuzz_bus SEED SECONDS
 *
 * Checked every cycle: failed replies == injected faults; a servo whose replies were good
 * shows exactly its registers (converted), one whose replies failed keeps its last good
 * value; the goals the servos received are the ones sent. Exit 0 with a summary line.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "bus_model.h"
#include "bus_sim.h"

static uint64_t rng_state;

static uint32_t below(uint32_t n)
{
    rng_state ^= rng_state >> 12;
    rng_state ^= rng_state << 25;
    rng_state ^= rng_state >> 27;
    return (uint32_t)(((rng_state * 2685821657736338717ull) >> 32) % n);
}

static double uniform(void) { return below(1000001u) / 1e6; }

int main(int argc, char **argv)
{
    if (argc != 3) {
        fprintf(stderr, "usage: %s SEED SECONDS\n", argv[0]);
        return 2;
    }
    rng_state = strtoull(argv[1], NULL, 10) * 0x9E3779B97F4A7C15ull + 1u;
    double budget_s = strtod(argv[2], NULL);
    clock_t start = clock();
    unsigned long runs = 0, cycles = 0, faults = 0;
    while ((double)(clock() - start) / CLOCKS_PER_SEC < budget_s) {
        BusConfig config;
        uint8_t ids[BUS_N_SERVOS];
        for (int i = 0; i < BUS_N_SERVOS; ++i) {
            ids[i] = (uint8_t)(i * 40 + below(40)); /* distinct, 0..239 */
            config.ids[i] = ids[i];
            config.zero_offset_ticks[i] = (int)below(4096);
            config.direction[i] = below(2) ? 1 : -1;
        }
        config.speed_unit_rad_s = 0.114 * 6.283185307179586 / 60.0;
        config.load_unit = 0.001;
        config.current_unit_A = 0.0045;
        config.read_mode = below(2) ? BUS_READ_BULK : BUS_READ_EACH;
        config.failure_limit = 1 + (int)below(5);
        BusSimConfig sim_config = {1e6, 0.0, 1e-4, 0.0, 0.0, 0.0};
        int regime = (int)below(4);
        sim_config.loss_rate = regime == 0 ? 0.0 : uniform() * (regime == 3 ? 1.0 : 0.3);
        sim_config.timeout_rate = regime == 0 ? 0.0 : uniform() * 0.2;
        sim_config.corrupt_rate = regime == 0 ? 0.0 : uniform();
        static BusSim sim;
        static BusHost host;
        bus_sim_init(&sim, &sim_config, ids, below(1u << 31));
        bus_host_reset(&host);
        BusLink link = bus_sim_link(&sim);
        JointState previous = host.joints;
        for (int cycle = 0; cycle < 50; ++cycle) {
            int position[BUS_N_SERVOS], speed[BUS_N_SERVOS], load[BUS_N_SERVOS], current[BUS_N_SERVOS];
            int goals[BUS_N_SERVOS], servo_ok[BUS_N_SERVOS];
            for (int i = 0; i < BUS_N_SERVOS; ++i) {
                position[i] = (int)below(4096);
                speed[i] = (int)below(2048);
                load[i] = (int)below(2048);
                current[i] = (int)below(4096);
                goals[i] = (int)below(4096);
            }
            bus_sim_start_cycle(&sim, position, speed, load, current);
            if (bus_write_goals(&config, &host, &link, goals) != 0) {
                printf("FAIL run %lu: SYNC_WRITE not sent\n", runs);
                return 1;
            }
            for (int i = 0; i < BUS_N_SERVOS; ++i) {
                if (bus_sim_goal_ticks(&sim, i) != goals[i]) {
                    printf("FAIL run %lu: servo %d received goal %d, sent %d\n", runs, i,
                           bus_sim_goal_ticks(&sim, i), goals[i]);
                    return 1;
                }
            }
            bus_read_state(&config, &host, &link, servo_ok);
            if (host.failed_replies != sim.injected_faults) {
                printf("FAIL run %lu: %ld failed replies, %ld injected\n", runs,
                       host.failed_replies, sim.injected_faults);
                return 1;
            }
            for (int i = 0; i < BUS_N_SERVOS; ++i) {
                double fresh = bus_position_rad(&config, i, position[i]);
                double fresh_current = bus_current_A(&config, i, current[i]);
                double got = host.joints.position_rad[i];
                double got_current = host.joints.current_A[i];
                int position_fresh = got == fresh;
                int current_fresh = got_current == fresh_current;
                if (servo_ok[i] && !(position_fresh && current_fresh)) {
                    printf("FAIL run %lu: servo %d read ok but not its registers\n", runs, i);
                    return 1;
                }
                if (!position_fresh && got != previous.position_rad[i]) {
                    printf("FAIL run %lu: servo %d position neither fresh nor held\n", runs, i);
                    return 1;
                }
                if (!current_fresh && got_current != previous.current_A[i]) {
                    printf("FAIL run %lu: servo %d current neither fresh nor held\n", runs, i);
                    return 1;
                }
            }
            previous = host.joints;
            ++cycles;
        }
        faults += (unsigned long)sim.injected_faults;
        ++runs;
    }
    printf("ok runs=%lu cycles=%lu faults=%lu\n", runs, cycles, faults);
    return 0;
}
