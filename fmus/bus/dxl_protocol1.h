/*
 * dxl_protocol1.h: Dynamixel Protocol 1.0 codec (pure C99, no I/O, no allocation).
 *
 * Instruction packet: FF FF ID LEN INST P1..PN CHK, status packet: FF FF ID LEN ERR P1..PN CHK,
 * LEN = N + 2, CHK = ~(ID + LEN + INST/ERR + sum P) & 0xFF (ROBOTIS e-manual, Protocol 1.0).
 *
 * Encoders write one whole packet into a caller buffer and return its size in bytes, or 0
 * when the arguments are invalid or the buffer is too small (nothing useful is written).
 *
 * The decoder is a byte-stream parser: feed it any bytes (garbage, truncated or over-long
 * packets, several packets at once); it returns one event at a time and resynchronises on
 * the next FF FF header after anything that is not a valid packet. It keeps at most one
 * candidate packet (DXL_MAX_PACKET_BYTES) and never reads or writes outside its buffers.
 */
#ifndef RSS6_DXL_PROTOCOL1_H
#define RSS6_DXL_PROTOCOL1_H

#include <stddef.h>
#include <stdint.h>

#define DXL_HEADER_BYTE 0xFFu
#define DXL_BROADCAST_ID 0xFEu
#define DXL_MAX_ID 0xFDu                   /* 0..253 are servo IDs */
#define DXL_MAX_PARAMS 253u                /* LEN is one byte: N = LEN - 2 <= 253 */
#define DXL_MAX_PACKET_BYTES (DXL_MAX_PARAMS + 6u)
#define DXL_OVERHEAD_BYTES 6u              /* FF FF ID LEN INST/ERR CHK */

enum {
    DXL_INST_PING = 0x01,
    DXL_INST_READ = 0x02,
    DXL_INST_WRITE = 0x03,
    DXL_INST_REG_WRITE = 0x04,
    DXL_INST_ACTION = 0x05,
    DXL_INST_FACTORY_RESET = 0x06,
    DXL_INST_SYNC_WRITE = 0x83,
    DXL_INST_BULK_READ = 0x92
};

/* Status packet error bits. */
enum {
    DXL_ERROR_INPUT_VOLTAGE = 1u << 0,
    DXL_ERROR_ANGLE_LIMIT = 1u << 1,
    DXL_ERROR_OVERHEATING = 1u << 2,
    DXL_ERROR_RANGE = 1u << 3,
    DXL_ERROR_CHECKSUM = 1u << 4,
    DXL_ERROR_OVERLOAD = 1u << 5,
    DXL_ERROR_INSTRUCTION = 1u << 6
};

/* One decoded packet: `code` is the instruction (instruction packets) or the error byte
 * (status packets); the stream does not say which, the caller knows what it expects. */
typedef struct {
    uint8_t id;
    uint8_t code;
    uint8_t n_params;
    uint8_t params[DXL_MAX_PARAMS];
} DxlPacket;

/* One BULK_READ entry: read `length` bytes from `address` of servo `id`. */
typedef struct {
    uint8_t id;
    uint8_t address;
    uint8_t length;
} DxlBulkReadEntry;

/* ---- encoding --------------------------------------------------------------------------- */

/* Checksum over `n` bytes starting at the ID byte (ID, LEN, INST/ERR, params). */
uint8_t dxl_checksum(const uint8_t *from_id, size_t n);

/* Any packet: header, id, LEN, `code` (instruction or error byte), params, checksum. */
size_t dxl_encode_packet(uint8_t id, uint8_t code, const uint8_t *params, size_t n_params,
                         uint8_t *out, size_t capacity);

size_t dxl_encode_ping(uint8_t id, uint8_t *out, size_t capacity);
size_t dxl_encode_read(uint8_t id, uint8_t address, uint8_t length, uint8_t *out, size_t capacity);
size_t dxl_encode_write(uint8_t id, uint8_t address, const uint8_t *data, size_t n_data,
                        uint8_t *out, size_t capacity);
/* SYNC_WRITE to `n_servos` servos: `data` holds n_servos blocks of `data_length` bytes,
 * block k for ids[k]. LEN = (data_length + 1) * n_servos + 4. */
size_t dxl_encode_sync_write(uint8_t address, uint8_t data_length, const uint8_t *ids,
                             const uint8_t *data, size_t n_servos, uint8_t *out, size_t capacity);
/* BULK_READ (MX series): params 0x00, then length, id, address per entry. LEN = 3 N + 3. */
size_t dxl_encode_bulk_read(const DxlBulkReadEntry *entries, size_t n_entries, uint8_t *out,
                            size_t capacity);
/* Status packet with `error` bits and `n_params` data bytes. */
size_t dxl_encode_status(uint8_t id, uint8_t error, const uint8_t *params, size_t n_params,
                         uint8_t *out, size_t capacity);

/* ---- decoding --------------------------------------------------------------------------- */

typedef enum {
    DXL_PARSE_NEED_MORE,    /* every byte given was consumed; no complete packet yet */
    DXL_PARSE_PACKET,       /* `packet` holds a packet with a valid checksum */
    DXL_PARSE_BAD_CHECKSUM  /* a well-framed packet failed its checksum; resynchronising */
} DxlParseEvent;

typedef struct {
    uint8_t buffer[DXL_MAX_PACKET_BYTES];
    size_t start;           /* first byte of the current candidate */
    size_t fill;            /* one past the last buffered byte */
    size_t emitted_bytes;   /* size of the packet returned last, dropped at the next feed */
    unsigned long discarded_bytes;  /* bytes skipped while looking for a header */
    unsigned long bad_checksums;
} DxlParser;

void dxl_parser_reset(DxlParser *parser);

/* Consume bytes from `bytes[0..n)` until an event; `*consumed` tells how many were used.
 * Call again with the rest (and finally with n = 0) until it returns DXL_PARSE_NEED_MORE:
 * a buffer may hold more than one packet. */
DxlParseEvent dxl_parser_feed(DxlParser *parser, const uint8_t *bytes, size_t n, size_t *consumed,
                              DxlPacket *packet);

/* The packet returned last is not what the caller expected (wrong ID or length, e.g. a
 * corrupted LEN that swallowed the next packet): forget it and rescan its bytes after its
 * first header byte, so a packet hidden inside it is still found. */
void dxl_parser_reject_last(DxlParser *parser);

/* No more bytes will come (timeout): give up the incomplete candidate and rescan the rest.
 * Returns 1 if there was something to give up. Loop feed(n = 0) after it. */
int dxl_parser_give_up_partial(DxlParser *parser);

/* ---- interpreting decoded instruction packets ----------------------------------------- */

typedef enum {
    DXL_DECODE_OK,
    DXL_DECODE_WRONG_INSTRUCTION,
    DXL_DECODE_BAD_LENGTH   /* parameter count inconsistent with the instruction */
} DxlDecodeStatus;

DxlDecodeStatus dxl_decode_read(const DxlPacket *packet, uint8_t *address, uint8_t *length);
/* `*data` points into packet->params. */
DxlDecodeStatus dxl_decode_write(const DxlPacket *packet, uint8_t *address, const uint8_t **data,
                                 size_t *n_data);
/* Block k: servo id params[2 + k (L + 1)], data at params[3 + k (L + 1)] (L bytes). */
DxlDecodeStatus dxl_decode_sync_write(const DxlPacket *packet, uint8_t *address,
                                      uint8_t *data_length, size_t *n_servos);
/* Writes up to `max_entries` entries; a packet with more is DXL_DECODE_BAD_LENGTH. */
DxlDecodeStatus dxl_decode_bulk_read(const DxlPacket *packet, DxlBulkReadEntry *entries,
                                     size_t max_entries, size_t *n_entries);

#endif /* RSS6_DXL_PROTOCOL1_H */
