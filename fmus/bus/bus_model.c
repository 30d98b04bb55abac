/* bus_model.c: host-side conversions and Protocol 1.0 transactions (see bus_model.h). */
#include "bus_model.h"

#include <math.h>
#include <string.h>

static const double TWO_PI = 6.283185307179586;

static const struct {
    uint8_t address;
    uint8_t length;
} GROUPS[BUS_N_GROUPS] = {
    [BUS_GROUP_MOTION] = {MX_ADDRESS_PRESENT_POSITION, 6},
    [BUS_GROUP_CURRENT] = {MX_ADDRESS_CURRENT, 2},
};

int bus_goal_ticks(const BusConfig *config, int servo, double angle_rad)
{
    double ticks = config->zero_offset_ticks[servo]
                   + config->direction[servo] * angle_rad * BUS_TICKS_PER_REV / TWO_PI;
    if (!(ticks > 0.0)) { /* also NaN */
        return 0;
    }
    if (ticks > BUS_TICKS_PER_REV - 1) {
        return BUS_TICKS_PER_REV - 1;
    }
    return (int)lround(ticks);
}

double bus_position_rad(const BusConfig *config, int servo, int ticks)
{
    return config->direction[servo] * (ticks - config->zero_offset_ticks[servo]) * TWO_PI
           / BUS_TICKS_PER_REV;
}

/* Bits 0..9 magnitude, bit 10 = negative servo sense; in the joint's sense. */
static double signed_magnitude(const BusConfig *config, int servo, int reg)
{
    int magnitude = reg & 0x3FF;
    int servo_sign = (reg & 0x400) ? -1 : 1;
    return (double)(config->direction[servo] * servo_sign * magnitude);
}

double bus_velocity_rad_s(const BusConfig *config, int servo, int speed_register)
{
    return signed_magnitude(config, servo, speed_register) * config->speed_unit_rad_s;
}

double bus_load_fraction(const BusConfig *config, int servo, int load_register)
{
    return signed_magnitude(config, servo, load_register) * config->load_unit;
}

double bus_current_A(const BusConfig *config, int servo, int current_register)
{
    return config->direction[servo] * config->current_unit_A * (current_register - 2048);
}

void bus_host_reset(BusHost *host)
{
    memset(host, 0, sizeof *host);
    dxl_parser_reset(&host->parser);
}

int bus_write_goals(const BusConfig *config, BusHost *host, const BusLink *link,
                    const int goal_ticks[BUS_N_SERVOS])
{
    uint8_t data[2 * BUS_N_SERVOS];
    uint8_t packet[DXL_MAX_PACKET_BYTES];
    for (int i = 0; i < BUS_N_SERVOS; ++i) {
        data[2 * i] = (uint8_t)(goal_ticks[i] & 0xFF);
        data[2 * i + 1] = (uint8_t)((goal_ticks[i] >> 8) & 0xFF);
    }
    size_t size = dxl_encode_sync_write(MX_ADDRESS_GOAL_POSITION, 2, config->ids, data,
                                        BUS_N_SERVOS, packet, sizeof packet);
    if (size == 0 || link->send(link->context, packet, size) != 0) {
        host->link_errors += 1;
        return -1;
    }
    return 0;
}

static unsigned register_word(const uint8_t *bytes) { return bytes[0] | ((unsigned)bytes[1] << 8); }

static void store_reply(const BusConfig *config, BusHost *host, int servo, BusReadGroup group,
                        const DxlPacket *reply)
{
    const uint8_t *data = reply->params;
    JointState *joints = &host->joints;
    host->status_error[servo] = reply->code;
    if (group == BUS_GROUP_MOTION) {
        joints->position_rad[servo] = bus_position_rad(config, servo, (int)register_word(data));
        joints->velocity_rad_s[servo] = bus_velocity_rad_s(config, servo, (int)register_word(data + 2));
        joints->load[servo] = bus_load_fraction(config, servo, (int)register_word(data + 4));
    } else {
        joints->current_A[servo] = bus_current_A(config, servo, (int)register_word(data));
    }
}

/* One pending reply per servo in `expected` (1 = waiting). A packet is accepted only if it
 * comes from a waiting servo and carries exactly the group's length; anything else is
 * rejected so the parser rescans its bytes. */
static void accept_packets(const BusConfig *config, BusHost *host, BusReadGroup group,
                           const uint8_t *bytes, size_t n, int expected[BUS_N_SERVOS],
                           int *n_waiting)
{
    DxlPacket packet;
    size_t offset = 0;
    for (;;) {
        size_t used = 0;
        DxlParseEvent event = dxl_parser_feed(&host->parser, bytes + offset, n - offset, &used,
                                              &packet);
        offset += used;
        if (event == DXL_PARSE_NEED_MORE) {
            return;
        }
        if (event != DXL_PARSE_PACKET) {
            continue;
        }
        int servo = -1;
        for (int i = 0; i < BUS_N_SERVOS; ++i) {
            if (expected[i] && config->ids[i] == packet.id) {
                servo = i;
            }
        }
        if (servo < 0 || packet.n_params != GROUPS[group].length) {
            dxl_parser_reject_last(&host->parser);
            continue;
        }
        store_reply(config, host, servo, group, &packet);
        expected[servo] = 0;
        *n_waiting -= 1;
    }
}

/* Send one instruction and collect the replies of the servos marked in `expected`. */
static void transact(const BusConfig *config, BusHost *host, const BusLink *link,
                     BusReadGroup group, const uint8_t *instruction, size_t size,
                     int expected[BUS_N_SERVOS], int n_waiting)
{
    uint8_t received[BUS_N_SERVOS * DXL_MAX_PACKET_BYTES];
    dxl_parser_reset(&host->parser);
    if (link->flush != NULL) {
        link->flush(link->context);
    }
    if (size == 0 || link->send(link->context, instruction, size) != 0) {
        host->link_errors += 1;
        return;
    }
    while (n_waiting > 0) {
        size_t n = link->receive(link->context, received, sizeof received);
        if (n == 0) {
            /* Timeout: no more bytes. Salvage packets hidden in incomplete candidates. */
            while (n_waiting > 0 && dxl_parser_give_up_partial(&host->parser)) {
                accept_packets(config, host, group, NULL, 0, expected, &n_waiting);
            }
            return;
        }
        accept_packets(config, host, group, received, n, expected, &n_waiting);
    }
}

/* Read one register group of every servo; `missing[i]` = 1 if servo i did not answer. */
static void read_group(const BusConfig *config, BusHost *host, const BusLink *link,
                       BusReadGroup group, int missing[BUS_N_SERVOS])
{
    uint8_t instruction[DXL_MAX_PACKET_BYTES];
    if (config->read_mode == BUS_READ_BULK) {
        DxlBulkReadEntry entries[BUS_N_SERVOS];
        for (int i = 0; i < BUS_N_SERVOS; ++i) {
            entries[i].id = config->ids[i];
            entries[i].address = GROUPS[group].address;
            entries[i].length = GROUPS[group].length;
            missing[i] = 1;
        }
        size_t size = dxl_encode_bulk_read(entries, BUS_N_SERVOS, instruction, sizeof instruction);
        transact(config, host, link, group, instruction, size, missing, BUS_N_SERVOS);
        return;
    }
    for (int i = 0; i < BUS_N_SERVOS; ++i) {
        int waiting[BUS_N_SERVOS] = {0};
        waiting[i] = 1;
        size_t size = dxl_encode_read(config->ids[i], GROUPS[group].address, GROUPS[group].length,
                                      instruction, sizeof instruction);
        transact(config, host, link, group, instruction, size, waiting, 1);
        missing[i] = waiting[i];
    }
}

int bus_read_state(const BusConfig *config, BusHost *host, const BusLink *link,
                   int servo_ok[BUS_N_SERVOS])
{
    int failed = 0;
    for (int i = 0; i < BUS_N_SERVOS; ++i) {
        servo_ok[i] = 1;
    }
    for (int group = 0; group < BUS_N_GROUPS; ++group) {
        int missing[BUS_N_SERVOS];
        read_group(config, host, link, (BusReadGroup)group, missing);
        for (int i = 0; i < BUS_N_SERVOS; ++i) {
            if (missing[i]) {
                servo_ok[i] = 0;
                ++failed;
            }
        }
    }
    for (int i = 0; i < BUS_N_SERVOS; ++i) {
        host->consecutive_failures[i] = servo_ok[i] ? 0 : host->consecutive_failures[i] + 1;
    }
    host->failed_replies += failed;
    return failed;
}

int bus_ok(const BusConfig *config, const BusHost *host)
{
    for (int i = 0; i < BUS_N_SERVOS; ++i) {
        if (host->consecutive_failures[i] >= config->failure_limit) {
            return 0;
        }
    }
    return 1;
}
