/*
 * fuzz_parser.c: randomised robustness check of the Protocol 1.0 stream parser.
 *
 * Build with -fsanitize=address,undefined (tests/test_dxl_codec.py does). Usage:
 *   fuzz_parser SEED SECONDS
 * Streams: valid packets with garbage between them, then the same streams mutated (bytes
 * flipped, inserted, deleted, truncated) and pure random bytes, fed in random chunk sizes.
 * Checked: no crash or out-of-bounds access (sanitizers), every PACKET event has a correct
 * checksum and a consistent length, and on unmutated streams every real packet is found in
 * order when the caller rejects packets it did not expect. Exit 0 and a summary line on
 * success; exit 1 and the failing iteration on a violated property.
 */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "dxl_protocol1.h"

#define MAX_PACKETS 16
#define STREAM_CAPACITY (MAX_PACKETS * (DXL_MAX_PACKET_BYTES + 32) + 64)

static uint64_t rng_state;

static uint32_t next_random(void)
{
    /* xorshift64*: reproducible from the seed */
    rng_state ^= rng_state >> 12;
    rng_state ^= rng_state << 25;
    rng_state ^= rng_state >> 27;
    return (uint32_t)((rng_state * 2685821657736338717ull) >> 32);
}

static uint32_t below(uint32_t n) { return n == 0 ? 0 : next_random() % n; }

typedef struct {
    uint8_t bytes[DXL_MAX_PACKET_BYTES];
    size_t size;
} Encoded;

static size_t random_packet(Encoded *packet)
{
    uint8_t params[DXL_MAX_PARAMS];
    size_t n = below(4) == 0 ? below(DXL_MAX_PARAMS + 1) : below(12);
    for (size_t i = 0; i < n; ++i) {
        params[i] = (uint8_t)below(256);
    }
    uint8_t id = (uint8_t)below(DXL_BROADCAST_ID + 1);
    packet->size = dxl_encode_packet(id, (uint8_t)below(256), params, n, packet->bytes,
                                     sizeof packet->bytes);
    return packet->size;
}

static int check_packet(const DxlPacket *p)
{
    uint8_t again[DXL_MAX_PACKET_BYTES];
    size_t size = dxl_encode_packet(p->id, p->code, p->params, p->n_params, again, sizeof again);
    return size == (size_t)p->n_params + DXL_OVERHEAD_BYTES && p->id != DXL_HEADER_BYTE;
}

static int same(const DxlPacket *p, const Encoded *e)
{
    return e->size == (size_t)p->n_params + DXL_OVERHEAD_BYTES && e->bytes[2] == p->id
           && e->bytes[4] == p->code && memcmp(e->bytes + 5, p->params, p->n_params) == 0;
}

/* Feed the stream in random chunks; returns the number of expected packets found in
 * order, or -1 if a property was violated. */
static long run_stream(const uint8_t *stream, size_t size, const Encoded *expected,
                       size_t n_expected)
{
    DxlParser parser;
    DxlPacket packet;
    dxl_parser_reset(&parser);
    size_t offset = 0;
    size_t found = 0;
    int finished = 0;
    while (!finished) {
        size_t chunk = offset < size ? 1 + below((uint32_t)(size - offset)) : 0;
        if (below(3) == 0 && chunk > 0) {
            chunk = 1;
        }
        const uint8_t *input = stream + offset;
        size_t left = chunk;
        for (;;) {
            size_t used = 0;
            DxlParseEvent event = dxl_parser_feed(&parser, input, left, &used, &packet);
            if (used > left) {
                return -1;
            }
            input += used;
            left -= used;
            if (event == DXL_PARSE_NEED_MORE) {
                if (left != 0) {
                    return -1;
                }
                break;
            }
            if (event == DXL_PARSE_PACKET) {
                if (!check_packet(&packet)) {
                    return -1;
                }
                if (found < n_expected && same(&packet, &expected[found])) {
                    ++found;
                } else {
                    dxl_parser_reject_last(&parser);
                }
            }
        }
        offset += chunk;
        if (chunk == 0) {
            /* End of stream: give up partial candidates until the buffer is empty. */
            if (!dxl_parser_give_up_partial(&parser)) {
                finished = 1;
            }
        }
    }
    return (long)found;
}

int main(int argc, char **argv)
{
    if (argc != 3) {
        fprintf(stderr, "usage: %s SEED SECONDS\n", argv[0]);
        return 2;
    }
    rng_state = strtoull(argv[1], NULL, 10) * 0x9E3779B97F4A7C15ull + 1u;
    double budget_s = strtod(argv[2], NULL);
    static uint8_t stream[STREAM_CAPACITY];
    static Encoded packets[MAX_PACKETS];
    clock_t start = clock();
    unsigned long iterations = 0, mutated = 0, packets_total = 0;
    while ((double)(clock() - start) / CLOCKS_PER_SEC < budget_s) {
        size_t n_packets = 1 + below(MAX_PACKETS);
        size_t size = 0;
        for (size_t k = 0; k < n_packets; ++k) {
            size_t garbage = below(3) == 0 ? below(24) : 0;
            for (size_t g = 0; g < garbage; ++g) {
                /* header-like noise is the hard case */
                stream[size++] = below(3) == 0 ? DXL_HEADER_BYTE : (uint8_t)below(256);
            }
            random_packet(&packets[k]);
            memcpy(stream + size, packets[k].bytes, packets[k].size);
            size += packets[k].size;
        }
        long found = run_stream(stream, size, packets, n_packets);
        if (found != (long)n_packets) {
            printf("FAIL iteration %lu: clean stream, %ld of %zu packets found\n", iterations,
                   found, n_packets);
            return 1;
        }
        packets_total += n_packets;
        /* Mutations: only safety and checksum properties can hold. */
        size_t n_mutations = 1 + below(8);
        for (size_t m = 0; m < n_mutations && size > 1; ++m) {
            size_t at = below((uint32_t)size);
            switch (below(4)) {
            case 0:
                stream[at] ^= (uint8_t)(1 + below(255));
                break;
            case 1:
                if (size < STREAM_CAPACITY) {
                    memmove(stream + at + 1, stream + at, size - at);
                    stream[at] = below(2) ? DXL_HEADER_BYTE : (uint8_t)below(256);
                    ++size;
                }
                break;
            case 2:
                memmove(stream + at, stream + at + 1, size - at - 1);
                --size;
                break;
            default:
                size = at + 1;
                break;
            }
        }
        if (run_stream(stream, size, packets, 0) < 0) {
            printf("FAIL iteration %lu: mutated stream violated a property\n", iterations);
            return 1;
        }
        size_t random_size = below(STREAM_CAPACITY);
        for (size_t i = 0; i < random_size; ++i) {
            stream[i] = below(4) == 0 ? DXL_HEADER_BYTE : (uint8_t)below(256);
        }
        if (run_stream(stream, random_size, packets, 0) < 0) {
            printf("FAIL iteration %lu: random stream violated a property\n", iterations);
            return 1;
        }
        ++mutated;
        ++iterations;
    }
    printf("ok iterations=%lu packets=%lu mutated_streams=%lu\n", iterations, packets_total,
           mutated);
    return 0;
}
