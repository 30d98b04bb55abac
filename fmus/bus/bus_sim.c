/* bus_sim.c: simulated MX-64 servos behind a timed, faulty wire (see bus_sim.h). */
#include "bus_sim.h"

#include <string.h>

/* splitmix64: small, fast, reproducible from any seed. Uniform in [0, 1). */
static double next_uniform(uint64_t *state)
{
    uint64_t z = (*state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    z ^= z >> 31;
    return (double)(z >> 11) * (1.0 / 9007199254740992.0);
}

static double byte_time_s(const BusSim *sim) { return BUS_BITS_PER_BYTE / sim->config.baud_bps; }

static void put_word(uint8_t *table, int address, int value)
{
    table[address] = (uint8_t)(value & 0xFF);
    table[address + 1] = (uint8_t)((value >> 8) & 0xFF);
}

void bus_sim_init(BusSim *sim, const BusSimConfig *config, const uint8_t ids[BUS_N_SERVOS],
                  uint64_t seed)
{
    memset(sim, 0, sizeof *sim);
    sim->config = *config;
    memcpy(sim->ids, ids, BUS_N_SERVOS);
    sim->rng_state = seed;
    dxl_parser_reset(&sim->parser);
    for (int i = 0; i < BUS_N_SERVOS; ++i) {
        put_word(sim->table[i], 0, 310); /* model number of the MX-64 */
        sim->table[i][MX_ADDRESS_ID] = ids[i];
        put_word(sim->table[i], MX_ADDRESS_GOAL_POSITION, 2048);
        put_word(sim->table[i], MX_ADDRESS_CURRENT, 2048);
    }
}

void bus_sim_start_cycle(BusSim *sim, const int present_position[BUS_N_SERVOS],
                         const int present_speed[BUS_N_SERVOS],
                         const int present_load[BUS_N_SERVOS], const int current[BUS_N_SERVOS])
{
    for (int i = 0; i < BUS_N_SERVOS; ++i) {
        put_word(sim->table[i], MX_ADDRESS_PRESENT_POSITION, present_position[i]);
        put_word(sim->table[i], MX_ADDRESS_PRESENT_POSITION + 2, present_speed[i]);
        put_word(sim->table[i], MX_ADDRESS_PRESENT_POSITION + 4, present_load[i]);
        put_word(sim->table[i], MX_ADDRESS_CURRENT, current[i]);
    }
    sim->wire_time_s = 0.0;
    sim->goals_received_s = 0.0;
}

int bus_sim_goal_ticks(const BusSim *sim, int servo)
{
    const uint8_t *goal = sim->table[servo] + MX_ADDRESS_GOAL_POSITION;
    return goal[0] | (goal[1] << 8);
}

static int servo_index(const BusSim *sim, uint8_t id)
{
    for (int i = 0; i < BUS_N_SERVOS; ++i) {
        if (sim->ids[i] == id) {
            return i;
        }
    }
    return -1;
}

/* Servo i answers with `length` bytes from `address` (error bit RANGE if outside the
 * table); faults are drawn here, in a fixed order, so a seed gives the same faults. */
static void answer(BusSim *sim, int servo, uint8_t address, uint8_t length)
{
    uint8_t *out = sim->reply + sim->reply_size;
    size_t room = sizeof sim->reply - sim->reply_size;
    size_t size;
    if ((size_t)address + length > MX_CONTROL_TABLE_BYTES) {
        size = dxl_encode_status(sim->ids[servo], DXL_ERROR_RANGE, NULL, 0, out, room);
    } else {
        size = dxl_encode_status(sim->ids[servo], 0, sim->table[servo] + address, length, out,
                                 room);
    }
    if (size == 0) {
        return;
    }
    double lost = next_uniform(&sim->rng_state);
    double late = next_uniform(&sim->rng_state);
    double corrupt = next_uniform(&sim->rng_state);
    double where = next_uniform(&sim->rng_state);
    double what = next_uniform(&sim->rng_state);
    if (lost < sim->config.loss_rate || late < sim->config.timeout_rate) {
        sim->injected_faults += 1; /* never reaches the host within its timeout */
        return;
    }
    if (corrupt < sim->config.corrupt_rate) {
        size_t at = (size_t)(where * (double)size);
        out[at < size ? at : size - 1] ^= (uint8_t)(1 + (int)(what * 255.0));
        sim->injected_faults += 1;
    }
    sim->reply_size += size;
    sim->packets_sent += 1;
    sim->wire_time_s += sim->config.return_delay_s + (double)size * byte_time_s(sim);
}

static void execute(BusSim *sim, const DxlPacket *packet)
{
    int servo = servo_index(sim, packet->id);
    uint8_t address, length, data_length;
    size_t n_servos, n_data, n_entries;
    const uint8_t *data;
    DxlBulkReadEntry entries[BUS_N_SERVOS * 4];
    switch (packet->code) {
    case DXL_INST_PING:
        if (servo >= 0) {
            answer(sim, servo, 0, 0);
        }
        break;
    case DXL_INST_READ:
        if (servo >= 0 && dxl_decode_read(packet, &address, &length) == DXL_DECODE_OK) {
            answer(sim, servo, address, length);
        }
        break;
    case DXL_INST_WRITE:
        if (servo >= 0 && dxl_decode_write(packet, &address, &data, &n_data) == DXL_DECODE_OK
            && (size_t)address + n_data <= MX_CONTROL_TABLE_BYTES) {
            memcpy(sim->table[servo] + address, data, n_data);
            answer(sim, servo, 0, 0);
        }
        break;
    case DXL_INST_SYNC_WRITE:
        if (dxl_decode_sync_write(packet, &address, &data_length, &n_servos) != DXL_DECODE_OK) {
            break;
        }
        for (size_t k = 0; k < n_servos; ++k) {
            const uint8_t *block = packet->params + 2 + k * ((size_t)data_length + 1);
            int target = servo_index(sim, block[0]);
            if (target >= 0 && (size_t)address + data_length <= MX_CONTROL_TABLE_BYTES) {
                memcpy(sim->table[target] + address, block + 1, data_length);
            }
        }
        sim->goals_received_s = sim->wire_time_s;
        break;
    case DXL_INST_BULK_READ:
        if (dxl_decode_bulk_read(packet, entries, sizeof entries / sizeof entries[0],
                                 &n_entries) != DXL_DECODE_OK) {
            break;
        }
        for (size_t k = 0; k < n_entries; ++k) {
            int target = servo_index(sim, entries[k].id);
            if (target >= 0) {
                answer(sim, target, entries[k].address, entries[k].length);
            }
        }
        break;
    default:
        break; /* instructions the bus never sends are ignored, as by a servo */
    }
}

static int sim_send(void *context, const uint8_t *bytes, size_t n)
{
    BusSim *sim = context;
    DxlPacket packet;
    size_t offset = 0;
    sim->wire_time_s += (double)n * byte_time_s(sim);
    for (;;) {
        size_t used = 0;
        DxlParseEvent event = dxl_parser_feed(&sim->parser, bytes + offset, n - offset, &used,
                                              &packet);
        offset += used;
        if (event == DXL_PARSE_NEED_MORE) {
            return 0;
        }
        if (event == DXL_PARSE_PACKET) {
            execute(sim, &packet);
        }
    }
}

static size_t sim_receive(void *context, uint8_t *out, size_t capacity)
{
    BusSim *sim = context;
    size_t available = sim->reply_size - sim->reply_read;
    if (available == 0) {
        sim->wire_time_s += sim->config.reply_timeout_s; /* the host waits in vain */
        return 0;
    }
    size_t n = available < capacity ? available : capacity;
    memcpy(out, sim->reply + sim->reply_read, n);
    sim->reply_read += n;
    return n;
}

static void sim_flush(void *context)
{
    BusSim *sim = context;
    sim->reply_size = 0;
    sim->reply_read = 0;
}

BusLink bus_sim_link(BusSim *sim)
{
    BusLink link = {sim, sim_send, sim_receive, sim_flush};
    return link;
}
