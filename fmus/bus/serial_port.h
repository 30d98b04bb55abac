/*
 * serial_port.h: a raw 8N1 tty (termios) as a BusLink, for driving real servos or a
 * pseudo-terminal with an emulator behind it. POSIX only; the single place with I/O.
 */
#ifndef RSS6_SERIAL_PORT_H
#define RSS6_SERIAL_PORT_H

#include <stddef.h>

#include "bus_model.h"

typedef struct {
    int fd;               /* -1 when closed */
    double timeout_s;     /* longest wait for the next bytes in receive */
    long baud_bps;
    long bytes_sent;      /* since open: the wire time of a lock-step servo end */
    long bytes_received;
} SerialPort;

/* Open `device` raw at `baud_bps` (a rate termios knows: 9600 .. 4000000). Returns 0, or -1
 * with a message naming the cause in `error` (at most `error_size` bytes). */
int serial_port_open(SerialPort *port, const char *device, long baud_bps, double timeout_s,
                     char *error, size_t error_size);

/* Idempotent. */
void serial_port_close(SerialPort *port);

/* The BusLink whose context is `port`. */
BusLink serial_port_link(SerialPort *port);

/* Monotonic wall-clock seconds, for measuring real cycle times. */
double serial_port_now_s(void);

#endif /* RSS6_SERIAL_PORT_H */
