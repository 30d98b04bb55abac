/*
 * bus_sim.h: the servo end of the bus in simulation, as a BusLink.
 *
 * Six MX-64 control tables receive the host's instruction bytes through their own
 * Protocol 1.0 parser and answer with status packets built from their registers (present
 * position, speed, load and current come from the plant). The wire is timed: every byte
 * costs 10 bits at the baud rate, every status packet the servo's return delay, every
 * missing reply the host's timeout. Faults are drawn per status packet from a seeded
 * generator: lost, late (after the host's timeout) or one byte corrupted.
 */
#ifndef RSS6_BUS_SIM_H
#define RSS6_BUS_SIM_H

#include <stdint.h>

#include "bus_model.h"

typedef struct {
    double baud_bps;
    double return_delay_s;
    double reply_timeout_s;
    double loss_rate;     /* each probability in [0, 1] */
    double timeout_rate;
    double corrupt_rate;
} BusSimConfig;

typedef struct {
    BusSimConfig config;
    uint8_t ids[BUS_N_SERVOS];
    uint8_t table[BUS_N_SERVOS][MX_CONTROL_TABLE_BYTES];
    DxlParser parser;                         /* the servos' side of the wire */
    uint8_t reply[BUS_N_SERVOS * DXL_MAX_PACKET_BYTES];
    size_t reply_size;
    size_t reply_read;
    uint64_t rng_state;
    double wire_time_s;                       /* bus time since bus_sim_start_cycle */
    double goals_received_s;                  /* wire time when the last SYNC_WRITE arrived */
    long injected_faults;                     /* since start */
    long packets_sent;                        /* status packets put on the wire */
} BusSim;

void bus_sim_init(BusSim *sim, const BusSimConfig *config, const uint8_t ids[BUS_N_SERVOS],
                  uint64_t seed);

/* Load the plant's registers into the control tables and zero the cycle's wire time. */
void bus_sim_start_cycle(BusSim *sim, const int present_position[BUS_N_SERVOS],
                         const int present_speed[BUS_N_SERVOS],
                         const int present_load[BUS_N_SERVOS],
                         const int current[BUS_N_SERVOS]);

/* Goal position register of servo i as last written over the wire. */
int bus_sim_goal_ticks(const BusSim *sim, int servo);

/* The BusLink whose context is `sim`. */
BusLink bus_sim_link(BusSim *sim);

#endif /* RSS6_BUS_SIM_H */
