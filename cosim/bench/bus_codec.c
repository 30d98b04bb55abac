/*
 * bench_codec.c: native encode + decode rate of the SYNC_WRITE of six goal positions.
 * Usage: bench_codec N_PACKETS. Prints `packets_per_s <rate> checksum <sum>` (the sum of
 * decoded goals keeps the loop from being optimised away and is checked by the caller).
 */
#define _POSIX_C_SOURCE 199309L
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "dxl_protocol1.h"

#define N_SERVOS 6
#define GOAL_POSITION_ADDRESS 30

int main(int argc, char **argv)
{
    long n_packets = argc > 1 ? strtol(argv[1], NULL, 10) : 1000000L;
    if (n_packets <= 0) {
        fprintf(stderr, "bench_codec: N_PACKETS must be positive\n");
        return 2;
    }
    const uint8_t ids[N_SERVOS] = {1, 2, 3, 4, 5, 6};
    uint8_t goals[2 * N_SERVOS];
    uint8_t wire[DXL_MAX_PACKET_BYTES];
    DxlParser parser;
    DxlPacket packet;
    dxl_parser_reset(&parser);
    unsigned long long decoded_sum = 0;
    long decoded = 0;
    struct timespec start, stop;
    clock_gettime(CLOCK_MONOTONIC, &start);
    for (long k = 0; k < n_packets; ++k) {
        for (int s = 0; s < N_SERVOS; ++s) {
            unsigned ticks = (unsigned)((k + 97 * s) & 0x0FFF);
            goals[2 * s] = (uint8_t)(ticks & 0xFF);
            goals[2 * s + 1] = (uint8_t)(ticks >> 8);
        }
        size_t size = dxl_encode_sync_write(GOAL_POSITION_ADDRESS, 2, ids, goals, N_SERVOS, wire,
                                            sizeof wire);
        size_t used = 0;
        if (dxl_parser_feed(&parser, wire, size, &used, &packet) != DXL_PARSE_PACKET) {
            fprintf(stderr, "bench_codec: packet %ld not decoded\n", k);
            return 1;
        }
        uint8_t address, length;
        size_t n_servos;
        if (dxl_decode_sync_write(&packet, &address, &length, &n_servos) != DXL_DECODE_OK
            || n_servos != N_SERVOS) {
            fprintf(stderr, "bench_codec: packet %ld not a sync write of six\n", k);
            return 1;
        }
        for (size_t s = 0; s < n_servos; ++s) {
            const uint8_t *block = packet.params + 2 + s * (length + 1u);
            decoded_sum += (unsigned)block[1] | ((unsigned)block[2] << 8);
        }
        ++decoded;
    }
    clock_gettime(CLOCK_MONOTONIC, &stop);
    double elapsed_s = (double)(stop.tv_sec - start.tv_sec) + 1e-9 * (double)(stop.tv_nsec - start.tv_nsec);
    printf("packets_per_s %.6g decoded %ld checksum %llu\n", (double)decoded / elapsed_s, decoded,
           decoded_sum);
    return 0;
}
