/* serial_port.c: termios raw tty as a BusLink (see serial_port.h). */
#define _DEFAULT_SOURCE /* cfmakeraw, B1000000.. on glibc */
#include "serial_port.h"

#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <stdio.h>
#include <string.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

static const struct {
    long bps;
    speed_t code;
} BAUD_RATES[] = {
    {9600, B9600},       {19200, B19200},     {38400, B38400},     {57600, B57600},
    {115200, B115200},   {230400, B230400},   {460800, B460800},   {500000, B500000},
    {576000, B576000},   {921600, B921600},   {1000000, B1000000}, {1152000, B1152000},
    {1500000, B1500000}, {2000000, B2000000}, {2500000, B2500000}, {3000000, B3000000},
    {3500000, B3500000}, {4000000, B4000000},
};

double serial_port_now_s(void)
{
    struct timespec now;
    clock_gettime(CLOCK_MONOTONIC, &now);
    return (double)now.tv_sec + 1e-9 * (double)now.tv_nsec;
}

int serial_port_open(SerialPort *port, const char *device, long baud_bps, double timeout_s,
                     char *error, size_t error_size)
{
    port->fd = -1;
    port->timeout_s = timeout_s;
    port->baud_bps = baud_bps;
    port->bytes_sent = port->bytes_received = 0;
    speed_t code = 0;
    int known = 0;
    for (size_t k = 0; k < sizeof BAUD_RATES / sizeof BAUD_RATES[0]; ++k) {
        if (BAUD_RATES[k].bps == baud_bps) {
            code = BAUD_RATES[k].code;
            known = 1;
        }
    }
    if (!known) {
        snprintf(error, error_size, "baud_rate %ld is not a termios rate (e.g. 57600, 1000000, "
                 "3000000)", baud_bps);
        return -1;
    }
    if (device == NULL || device[0] == '\0') {
        snprintf(error, error_size, "serial_device is empty");
        return -1;
    }
    int fd = open(device, O_RDWR | O_NOCTTY | O_NONBLOCK);
    if (fd < 0) {
        snprintf(error, error_size, "cannot open serial_device '%s': %s", device, strerror(errno));
        return -1;
    }
    struct termios settings;
    if (tcgetattr(fd, &settings) != 0) {
        snprintf(error, error_size, "serial_device '%s' is not a tty: %s", device, strerror(errno));
        close(fd);
        return -1;
    }
    cfmakeraw(&settings);
    settings.c_cflag |= CLOCAL | CREAD;
    settings.c_cc[VMIN] = 0;
    settings.c_cc[VTIME] = 0;
    if (cfsetispeed(&settings, code) != 0 || cfsetospeed(&settings, code) != 0
        || tcsetattr(fd, TCSANOW, &settings) != 0) {
        snprintf(error, error_size, "cannot set serial_device '%s' raw at %ld bit/s: %s", device,
                 baud_bps, strerror(errno));
        close(fd);
        return -1;
    }
    tcflush(fd, TCIOFLUSH);
    port->fd = fd;
    return 0;
}

void serial_port_close(SerialPort *port)
{
    if (port->fd >= 0) {
        close(port->fd);
        port->fd = -1;
    }
}

static int port_send(void *context, const uint8_t *bytes, size_t n)
{
    SerialPort *port = context;
    size_t written = 0;
    double deadline = serial_port_now_s() + port->timeout_s;
    while (written < n) {
        ssize_t k = write(port->fd, bytes + written, n - written);
        if (k > 0) {
            written += (size_t)k;
            port->bytes_sent += k;
            continue;
        }
        if (k < 0 && errno != EAGAIN && errno != EINTR) {
            return -1;
        }
        double left = deadline - serial_port_now_s();
        if (left <= 0.0) {
            return -1;
        }
        struct pollfd waiting = {port->fd, POLLOUT, 0};
        poll(&waiting, 1, (int)(left * 1000.0) + 1);
    }
    return 0;
}

static size_t port_receive(void *context, uint8_t *out, size_t capacity)
{
    SerialPort *port = context;
    double deadline = serial_port_now_s() + port->timeout_s;
    for (;;) {
        ssize_t k = read(port->fd, out, capacity);
        if (k > 0) {
            port->bytes_received += k;
            return (size_t)k;
        }
        if (k < 0 && errno != EAGAIN && errno != EINTR) {
            return 0;
        }
        double left = deadline - serial_port_now_s();
        if (left <= 0.0) {
            return 0;
        }
        struct pollfd waiting = {port->fd, POLLIN, 0};
        int timeout_ms = (int)(left * 1000.0) + 1;
        if (poll(&waiting, 1, timeout_ms) <= 0) {
            if (serial_port_now_s() >= deadline) {
                return 0;
            }
        }
    }
}

static void port_flush(void *context)
{
    SerialPort *port = context;
    tcflush(port->fd, TCIFLUSH);
}

BusLink serial_port_link(SerialPort *port)
{
    BusLink link = {port, port_send, port_receive, port_flush};
    return link;
}
