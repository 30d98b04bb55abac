/*
 * bus_model.h: the host end of a Dynamixel Protocol 1.0 bus to six MX-64 servos.
 *
 * Pure C99: register <-> SI conversions (docs/conventions.md, "Servo registers") and the
 * host's transactions (SYNC_WRITE of goals, READ or BULK_READ of the present state), which
 * talk to a BusLink: the simulated servos (bus_sim.h) or a tty (serial_port.h). Model/data
 * split: BusConfig is constant after initialization, BusHost is the workspace.
 */
#ifndef RSS6_BUS_MODEL_H
#define RSS6_BUS_MODEL_H

#include <stddef.h>
#include <stdint.h>

#include "dxl_protocol1.h"

#define BUS_N_SERVOS 6
#define BUS_TICKS_PER_REV 4096
#define BUS_BITS_PER_BYTE 10 /* 8N1: start bit, 8 data bits, stop bit */

/* MX-64 control table addresses and sizes used by the bus. */
enum {
    MX_ADDRESS_ID = 3,
    MX_ADDRESS_BAUD_RATE = 4,
    MX_ADDRESS_RETURN_DELAY = 5,
    MX_ADDRESS_GOAL_POSITION = 30,
    MX_ADDRESS_PRESENT_POSITION = 36, /* followed by present speed (38) and load (40) */
    MX_ADDRESS_CURRENT = 68,
    MX_CONTROL_TABLE_BYTES = 74
};

/* The two register groups read every cycle: 36..41 (position, speed, load), 68..69 (current). */
typedef enum { BUS_GROUP_MOTION, BUS_GROUP_CURRENT, BUS_N_GROUPS } BusReadGroup;

typedef enum { BUS_READ_BULK, BUS_READ_EACH } BusReadMode;

/* A byte channel to the servos. `receive` waits for the next bytes and returns how many
 * it got (0: nothing before the link's timeout); `flush` drops stale input. */
typedef struct {
    void *context;
    int (*send)(void *context, const uint8_t *bytes, size_t n); /* 0 ok, -1 failed */
    size_t (*receive)(void *context, uint8_t *out, size_t capacity);
    void (*flush)(void *context);
} BusLink;

typedef struct {
    uint8_t ids[BUS_N_SERVOS];
    int zero_offset_ticks[BUS_N_SERVOS];
    int direction[BUS_N_SERVOS];          /* +1 or -1 */
    double speed_unit_rad_s;              /* present speed LSB */
    double load_unit;                     /* present load LSB, fraction of max torque */
    double current_unit_A;                /* current LSB */
    BusReadMode read_mode;
    int failure_limit;                    /* consecutive failed reads that drop bus_ok */
} BusConfig;

/* Host-side view of the servos in SI joint units: last good values. */
typedef struct {
    double position_rad[BUS_N_SERVOS];
    double velocity_rad_s[BUS_N_SERVOS];
    double load[BUS_N_SERVOS];
    double current_A[BUS_N_SERVOS];
} JointState;

typedef struct {
    DxlParser parser;
    JointState joints;
    uint8_t status_error[BUS_N_SERVOS];   /* error byte of each servo's last good reply */
    int consecutive_failures[BUS_N_SERVOS];
    long failed_replies;                  /* since start */
    int link_errors;                      /* send failures since start */
} BusHost;

/* ---- conversions (docs/conventions.md "Servo registers") ------------------------------ */

/* ticks = zero + direction q 4096 / 2 pi, rounded and clamped to 0..4095. */
int bus_goal_ticks(const BusConfig *config, int servo, double angle_rad);
double bus_position_rad(const BusConfig *config, int servo, int ticks);
/* Speed and load: magnitude in bits 0..9, bit 10 set = the servo's negative sense. */
double bus_velocity_rad_s(const BusConfig *config, int servo, int speed_register);
double bus_load_fraction(const BusConfig *config, int servo, int load_register);
double bus_current_A(const BusConfig *config, int servo, int current_register);

/* ---- transactions ----------------------------------------------------------------------- */

void bus_host_reset(BusHost *host);

/* SYNC_WRITE the goal ticks of all servos. Returns 0, or -1 if the link failed. */
int bus_write_goals(const BusConfig *config, BusHost *host, const BusLink *link,
                    const int goal_ticks[BUS_N_SERVOS]);

/* Read both register groups of every servo (BULK_READ or READ per config->read_mode),
 * update the last good joint state of each servo whose reply was valid, hold the others,
 * count failures. `servo_ok[i]` is 1 if both groups of servo i were read. Returns the
 * number of failed replies of this call. */
int bus_read_state(const BusConfig *config, BusHost *host, const BusLink *link,
                   int servo_ok[BUS_N_SERVOS]);

/* 1 while no servo has failed `failure_limit` consecutive reads. */
int bus_ok(const BusConfig *config, const BusHost *host);

#endif /* RSS6_BUS_MODEL_H */
