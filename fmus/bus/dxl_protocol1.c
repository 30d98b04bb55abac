/* dxl_protocol1.c: Dynamixel Protocol 1.0 encoder and resynchronising stream parser. */
#include "dxl_protocol1.h"

#include <string.h>

uint8_t dxl_checksum(const uint8_t *from_id, size_t n)
{
    unsigned sum = 0u;
    for (size_t i = 0; i < n; ++i) {
        sum += from_id[i];
    }
    return (uint8_t)(~sum & 0xFFu);
}

size_t dxl_encode_packet(uint8_t id, uint8_t code, const uint8_t *params, size_t n_params,
                         uint8_t *out, size_t capacity)
{
    size_t total = n_params + DXL_OVERHEAD_BYTES;
    if (out == NULL || n_params > DXL_MAX_PARAMS || total > capacity || id == DXL_HEADER_BYTE
        || (n_params > 0 && params == NULL)) {
        return 0;
    }
    out[0] = DXL_HEADER_BYTE;
    out[1] = DXL_HEADER_BYTE;
    out[2] = id;
    out[3] = (uint8_t)(n_params + 2u);
    out[4] = code;
    if (n_params > 0) {
        memmove(out + 5, params, n_params);
    }
    out[total - 1] = dxl_checksum(out + 2, total - 3);
    return total;
}

size_t dxl_encode_ping(uint8_t id, uint8_t *out, size_t capacity)
{
    return dxl_encode_packet(id, DXL_INST_PING, NULL, 0, out, capacity);
}

size_t dxl_encode_read(uint8_t id, uint8_t address, uint8_t length, uint8_t *out, size_t capacity)
{
    const uint8_t params[2] = {address, length};
    return dxl_encode_packet(id, DXL_INST_READ, params, 2, out, capacity);
}

size_t dxl_encode_write(uint8_t id, uint8_t address, const uint8_t *data, size_t n_data,
                        uint8_t *out, size_t capacity)
{
    size_t total = n_data + 1 + DXL_OVERHEAD_BYTES;
    if (out == NULL || n_data == 0 || data == NULL || n_data + 1 > DXL_MAX_PARAMS
        || total > capacity || id == DXL_HEADER_BYTE) {
        return 0;
    }
    /* Params written in place: address then data, checksum last. */
    out[5] = address;
    memmove(out + 6, data, n_data);
    return dxl_encode_packet(id, DXL_INST_WRITE, out + 5, n_data + 1, out, capacity);
}

size_t dxl_encode_sync_write(uint8_t address, uint8_t data_length, const uint8_t *ids,
                             const uint8_t *data, size_t n_servos, uint8_t *out, size_t capacity)
{
    size_t n_params = 2 + n_servos * ((size_t)data_length + 1);
    size_t total = n_params + DXL_OVERHEAD_BYTES;
    if (out == NULL || ids == NULL || data == NULL || n_servos == 0 || data_length == 0
        || n_params > DXL_MAX_PARAMS || total > capacity) {
        return 0;
    }
    uint8_t *param = out + 5;
    *param++ = address;
    *param++ = data_length;
    for (size_t k = 0; k < n_servos; ++k) {
        if (ids[k] > DXL_MAX_ID) {
            return 0;
        }
        *param++ = ids[k];
        memcpy(param, data + k * data_length, data_length);
        param += data_length;
    }
    return dxl_encode_packet(DXL_BROADCAST_ID, DXL_INST_SYNC_WRITE, out + 5, n_params, out,
                             capacity);
}

size_t dxl_encode_bulk_read(const DxlBulkReadEntry *entries, size_t n_entries, uint8_t *out,
                            size_t capacity)
{
    size_t n_params = 1 + 3 * n_entries;
    size_t total = n_params + DXL_OVERHEAD_BYTES;
    if (out == NULL || entries == NULL || n_entries == 0 || n_params > DXL_MAX_PARAMS
        || total > capacity) {
        return 0;
    }
    uint8_t *param = out + 5;
    *param++ = 0x00;
    for (size_t k = 0; k < n_entries; ++k) {
        if (entries[k].id > DXL_MAX_ID || entries[k].length == 0) {
            return 0;
        }
        *param++ = entries[k].length;
        *param++ = entries[k].id;
        *param++ = entries[k].address;
    }
    return dxl_encode_packet(DXL_BROADCAST_ID, DXL_INST_BULK_READ, out + 5, n_params, out,
                             capacity);
}

size_t dxl_encode_status(uint8_t id, uint8_t error, const uint8_t *params, size_t n_params,
                         uint8_t *out, size_t capacity)
{
    if (id > DXL_MAX_ID) {
        return 0;
    }
    return dxl_encode_packet(id, error, params, n_params, out, capacity);
}

/* ---- parser ----------------------------------------------------------------------------- */

void dxl_parser_reset(DxlParser *parser)
{
    memset(parser, 0, sizeof *parser);
}

static void drop_front(DxlParser *parser, size_t n)
{
    parser->start += n;
    if (parser->start >= parser->fill) {
        parser->start = 0;
        parser->fill = 0;
    }
}

/* Expected size of the candidate at `start`, 0 while unknown; drops bytes that cannot
 * begin a packet. */
static size_t frame_candidate(DxlParser *parser)
{
    for (;;) {
        size_t available = parser->fill - parser->start;
        const uint8_t *head = parser->buffer + parser->start;
        if (available == 0) {
            return 0;
        }
        if (head[0] != DXL_HEADER_BYTE) {
            /* Skip to the next header byte in one go. */
            const uint8_t *next = memchr(head, DXL_HEADER_BYTE, available);
            size_t skip = next != NULL ? (size_t)(next - head) : available;
            parser->discarded_bytes += skip;
            drop_front(parser, skip);
            continue;
        }
        if (available < 2) {
            return 0;
        }
        if (head[1] != DXL_HEADER_BYTE) {
            parser->discarded_bytes += 1;
            drop_front(parser, 1);
            continue;
        }
        if (available < 3) {
            return 0;
        }
        if (head[2] == DXL_HEADER_BYTE) { /* FF FF FF: the first FF was noise */
            parser->discarded_bytes += 1;
            drop_front(parser, 1);
            continue;
        }
        if (available < 4) {
            return 0;
        }
        if (head[3] < 2u) { /* LEN counts at least INST/ERR and CHK */
            parser->discarded_bytes += 1;
            drop_front(parser, 1);
            continue;
        }
        return (size_t)head[3] + 4u;
    }
}

DxlParseEvent dxl_parser_feed(DxlParser *parser, const uint8_t *bytes, size_t n, size_t *consumed,
                              DxlPacket *packet)
{
    size_t used = 0;
    if (parser->emitted_bytes > 0) {
        drop_front(parser, parser->emitted_bytes);
        parser->emitted_bytes = 0;
    }
    for (;;) {
        size_t total = frame_candidate(parser);
        size_t available = parser->fill - parser->start;
        if (total > 0 && available >= total) {
            const uint8_t *head = parser->buffer + parser->start;
            if (dxl_checksum(head + 2, total - 3) != head[total - 1]) {
                parser->bad_checksums += 1;
                parser->discarded_bytes += 1;
                drop_front(parser, 1);
                *consumed = used;
                return DXL_PARSE_BAD_CHECKSUM;
            }
            packet->id = head[2];
            packet->code = head[4];
            packet->n_params = (uint8_t)(total - DXL_OVERHEAD_BYTES);
            memcpy(packet->params, head + 5, packet->n_params);
            parser->emitted_bytes = total;
            *consumed = used;
            return DXL_PARSE_PACKET;
        }
        if (used == n) {
            *consumed = used;
            return DXL_PARSE_NEED_MORE;
        }
        /* Make room at the front, then take as many bytes as the candidate still needs
         * (one at a time while its length is unknown). */
        if (parser->start > 0) {
            memmove(parser->buffer, parser->buffer + parser->start, available);
            parser->start = 0;
            parser->fill = available;
        }
        size_t wanted = total > 0 ? total - available : 1;
        size_t take = n - used < wanted ? n - used : wanted;
        memcpy(parser->buffer + parser->fill, bytes + used, take);
        parser->fill += take;
        used += take;
    }
}

void dxl_parser_reject_last(DxlParser *parser)
{
    if (parser->emitted_bytes > 0) {
        parser->emitted_bytes = 0;
        parser->discarded_bytes += 1;
        drop_front(parser, 1);
    }
}

int dxl_parser_give_up_partial(DxlParser *parser)
{
    if (parser->emitted_bytes > 0) {
        drop_front(parser, parser->emitted_bytes);
        parser->emitted_bytes = 0;
    }
    if (parser->fill == parser->start) {
        return 0;
    }
    parser->discarded_bytes += 1;
    drop_front(parser, 1);
    return 1;
}

/* ---- instruction interpretation -------------------------------------------------------- */

DxlDecodeStatus dxl_decode_read(const DxlPacket *packet, uint8_t *address, uint8_t *length)
{
    if (packet->code != DXL_INST_READ) {
        return DXL_DECODE_WRONG_INSTRUCTION;
    }
    if (packet->n_params != 2) {
        return DXL_DECODE_BAD_LENGTH;
    }
    *address = packet->params[0];
    *length = packet->params[1];
    return DXL_DECODE_OK;
}

DxlDecodeStatus dxl_decode_write(const DxlPacket *packet, uint8_t *address, const uint8_t **data,
                                 size_t *n_data)
{
    if (packet->code != DXL_INST_WRITE) {
        return DXL_DECODE_WRONG_INSTRUCTION;
    }
    if (packet->n_params < 2) {
        return DXL_DECODE_BAD_LENGTH;
    }
    *address = packet->params[0];
    *data = packet->params + 1;
    *n_data = (size_t)packet->n_params - 1;
    return DXL_DECODE_OK;
}

DxlDecodeStatus dxl_decode_sync_write(const DxlPacket *packet, uint8_t *address,
                                      uint8_t *data_length, size_t *n_servos)
{
    if (packet->code != DXL_INST_SYNC_WRITE) {
        return DXL_DECODE_WRONG_INSTRUCTION;
    }
    if (packet->n_params < 2 || packet->params[1] == 0) {
        return DXL_DECODE_BAD_LENGTH;
    }
    size_t block = (size_t)packet->params[1] + 1;
    size_t body = (size_t)packet->n_params - 2;
    if (body == 0 || body % block != 0) {
        return DXL_DECODE_BAD_LENGTH;
    }
    *address = packet->params[0];
    *data_length = packet->params[1];
    *n_servos = body / block;
    return DXL_DECODE_OK;
}

DxlDecodeStatus dxl_decode_bulk_read(const DxlPacket *packet, DxlBulkReadEntry *entries,
                                     size_t max_entries, size_t *n_entries)
{
    if (packet->code != DXL_INST_BULK_READ) {
        return DXL_DECODE_WRONG_INSTRUCTION;
    }
    if (packet->n_params < 4 || (packet->n_params - 1) % 3 != 0) {
        return DXL_DECODE_BAD_LENGTH;
    }
    size_t n = ((size_t)packet->n_params - 1) / 3;
    if (n > max_entries) {
        return DXL_DECODE_BAD_LENGTH;
    }
    for (size_t k = 0; k < n; ++k) {
        entries[k].length = packet->params[1 + 3 * k];
        entries[k].id = packet->params[2 + 3 * k];
        entries[k].address = packet->params[3 + 3 * k];
    }
    *n_entries = n;
    return DXL_DECODE_OK;
}
