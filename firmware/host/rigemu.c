/* The rig's firmware core on a POSIX host: the emulated device of the rig tests.
 *
 * The serial line is fd 0 (in) / fd 1 (out), normally the master side of a pty whose slave the
 * host opens as its serial port. The plant is on a link to the process that started us:
 * fd R (replies in) / fd W (events out), one line per message (firmware/README.md):
 *
 *   out  T <periods>           advance the plant by this many sample periods; reply
 *   in   <counts> <estop>      the encoder count after it and the e-stop input (0/1)
 *   out  V <microvolts> <t_us> the output changed
 *   out  C <code> <arg> <t_us> a valid in-sequence host frame (the state may refuse it)
 *   out  B <reason>            the core dropped a host line
 *   out  L <us>                a U arrived this long after the sample it answers
 *
 * Clock: a tick every period_us * stretch of wall time; with --lockstep also as soon as the
 * U for the last sample has arrived (the loop then runs as fast as the host answers, and
 * matches frictionlab.simulate's sampled-data loop). --stretch inf: no wall-clock ticks at
 * all, an emulated clock that only the host's commands (lock-step) and the clock link move:
 *
 *   in   <periods>             on fd C (--clock C): tick this many periods now
 *   out  K <periods>           on fd W: done (after the ticks' own T, V, C lines)
 *
 * Barrier: a 0x1D byte on the serial line is no protocol byte (frames are printable ASCII);
 * this board layer takes it out before the core sees it and answers "Y" on fd W once every
 * byte before it has been handled, so the host's tests know the device has read them.
 *
 * Wire faults for the host's tests:
 * --fault KIND:K with KIND one of drop dup corrupt swap skip stall noeol long garbage,
 * applied to the K-th sample line of a stream.
 *
 * Usage: rigemu [--lockstep] [--stretch F|inf] [--cpr N] [--period US] [--vmax UV]
 *               [--link R W] [--clock C] [--fault KIND:K]...
 *               (--link: the plant link's fds, default 3 4; --clock: none by default)
 */
#define _GNU_SOURCE /* ppoll */
#include <errno.h>
#include <math.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "rig_board.h"
#include "rig_core.h"

#define BARRIER '\x1d'  /* the tests' barrier byte, never passed to the core */

enum fault { F_DROP, F_DUP, F_CORRUPT, F_SWAP, F_SKIP, F_STALL, F_NOEOL, F_LONG, F_GARBAGE, F_N };
static const char *fault_names[F_N] = {"drop", "dup", "corrupt", "swap", "skip", "stall",
                                       "noeol", "long", "garbage"};
static long fault_at[F_N];

static rig_core core;
static int32_t raw_counts, zero_counts;
static int estop_input;
static long samples_sent;      /* sample lines of the current stream */
static int stalled, trickling;
static char held[RIG_LINE_MAX];
static size_t held_len;
static double last_sample_time;
static FILE *link_in, *link_out;

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static double t0;
static long long t_us(void) { return (long long)((now_s() - t0) * 1e6); }

static void write_all(const char *data, size_t n)
{
    while (n) {
        ssize_t w = write(1, data, n);
        if (w < 0) {
            if (errno == EINTR || errno == EAGAIN)
                continue;
            exit(0);                       /* the host side is gone */
        }
        data += w;
        n -= (size_t)w;
    }
}

void rig_board_send(const char *line, size_t n)
{
    const char *space = memchr(line, ' ', n);
    int is_sample = space && space[1] == 'D';
    if (space && space[1] == 'S')
        samples_sent = 0;
    if (stalled)
        return;
    if (!is_sample) {
        write_all(line, n);
        return;
    }
    long k = samples_sent++;
    last_sample_time = now_s();
    if (k == fault_at[F_STALL])
        stalled = 1;
    if (k == fault_at[F_NOEOL]) {
        trickling = 1;
        stalled = 1;
        return;
    }
    if (k == fault_at[F_DROP])
        return;
    if (k == fault_at[F_GARBAGE]) {
        write_all("12#4 garbage\n", 13);
        return;
    }
    if (k == fault_at[F_LONG]) {
        static char big[100001];
        memset(big, 'x', sizeof big - 1);
        big[sizeof big - 1] = '\n';
        write_all(big, sizeof big);
        return;
    }
    if (k == fault_at[F_CORRUPT]) {
        char copy[RIG_LINE_MAX];
        memcpy(copy, line, n);
        copy[n - 9] = copy[n - 9] == '7' ? '8' : '7';     /* a digit of the flags field */
        write_all(copy, n);
        return;
    }
    if (k == fault_at[F_SWAP]) {
        memcpy(held, line, n);
        held_len = n;
        return;
    }
    write_all(line, n);
    if (k == fault_at[F_DUP])
        write_all(line, n);
    if (held_len) {
        write_all(held, held_len);
        held_len = 0;
    }
}

void rig_board_output(int32_t microvolts)
{
    fprintf(link_out, "V %ld %lld\n", (long)microvolts, t_us());
    fflush(link_out);
}

int32_t rig_board_encoder(void) { return raw_counts - zero_counts; }
void rig_board_encoder_zero(void) { zero_counts = raw_counts; }
int rig_board_estop(void) { return estop_input; }

static void accepted(const rig_msg *m)
{
    fprintf(link_out, "C %c %ld %lld\n", m->code, m->nargs ? (long)m->arg[0] : 0L, t_us());
    if (m->code == 'U')
        fprintf(link_out, "L %ld\n", (long)((now_s() - last_sample_time) * 1e6));
    fflush(link_out);
}

static void dropped(int reason)
{
    fprintf(link_out, "B %d\n", reason);
    fflush(link_out);
}

static void advance_plant(uint32_t periods)
{
    long counts;
    int estop;
    fprintf(link_out, "T %lu\n", (unsigned long)periods);
    fflush(link_out);
    if (fscanf(link_in, "%ld %d", &counts, &estop) != 2)
        exit(0);                           /* the plant is gone */
    raw_counts = (int32_t)counts;
    estop_input = estop != 0;
}

static void tick(uint32_t elapsed)
{
    if (core.state == RIG_RUN && (long)samples_sent == fault_at[F_SKIP]) {
        fault_at[F_SKIP] = -1;
        advance_plant(1);                  /* the device misses this tick */
        elapsed++;
    }
    advance_plant(elapsed);
    rig_core_tick(&core, elapsed);
}

int main(int argc, char **argv)
{
    int lockstep = 0;
    double stretch = 1.0;
    long cpr = 8000, period_us = 4000, vmax_uv = 10000000;
    int link_r = 3, link_w = 4, clock_fd = -1;
    FILE *clock_in = NULL;
    for (int f = 0; f < F_N; f++)
        fault_at[f] = -1;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--lockstep"))
            lockstep = 1;
        else if (!strcmp(argv[i], "--stretch") && i + 1 < argc)
            stretch = atof(argv[++i]);
        else if (!strcmp(argv[i], "--cpr") && i + 1 < argc)
            cpr = atol(argv[++i]);
        else if (!strcmp(argv[i], "--period") && i + 1 < argc)
            period_us = atol(argv[++i]);
        else if (!strcmp(argv[i], "--vmax") && i + 1 < argc)
            vmax_uv = atol(argv[++i]);
        else if (!strcmp(argv[i], "--link") && i + 2 < argc) {
            link_r = atoi(argv[++i]);
            link_w = atoi(argv[++i]);
        } else if (!strcmp(argv[i], "--clock") && i + 1 < argc) {
            clock_fd = atoi(argv[++i]);
        } else if (!strcmp(argv[i], "--fault") && i + 1 < argc) {
            char *spec = argv[++i], *colon = strchr(spec, ':');
            int f;
            for (f = 0; f < F_N; f++)
                if (colon && (size_t)(colon - spec) == strlen(fault_names[f])
                    && !strncmp(spec, fault_names[f], (size_t)(colon - spec)))
                    break;
            if (f == F_N) {
                fprintf(stderr, "rigemu: unknown fault %s\n", spec);
                return 2;
            }
            fault_at[f] = atol(colon + 1);
        } else {
            fprintf(stderr, "rigemu: bad argument %s\n", argv[i]);
            return 2;
        }
    }
    if (!(stretch > 0) || cpr <= 0 || period_us <= 0 || vmax_uv <= 0) {
        fprintf(stderr, "rigemu: stretch, cpr, period and vmax must be > 0\n");
        return 2;
    }
    link_in = fdopen(link_r, "r");
    link_out = fdopen(link_w, "w");
    if (clock_fd >= 0)
        clock_in = fdopen(clock_fd, "r");
    if (!link_in || !link_out || (clock_fd >= 0 && !clock_in)) {
        fprintf(stderr, "rigemu: the plant link (or clock) fds are not open\n");
        return 2;
    }
    t0 = now_s();
    advance_plant(0);
    rig_core_init(&core, (int32_t)cpr, (int32_t)period_us, (int32_t)vmax_uv);
    core.on_accept = accepted;
    core.on_bad = dropped;
    const double period = 1e-6 * (double)period_us * stretch;
    double deadline = now_s() + period;
    for (;;) {
        double wait = trickling ? 0.001 : deadline - now_s();
        struct pollfd pfd[2] = {{0, POLLIN, 0}, {clock_fd, POLLIN, 0}};
        struct timespec ts = {0, 0};
        if (wait > 0 && !isinf(wait)) {
            ts.tv_sec = (time_t)wait;
            ts.tv_nsec = (long)((wait - (double)ts.tv_sec) * 1e9);
        }
        /* an emulated clock (stretch inf) waits for input only; fd -1 is ignored by poll */
        int ready = ppoll(pfd, 2, isinf(wait) ? NULL : &ts, NULL);
        if (ready < 0 && errno != EINTR)
            return 1;
        if (ready > 0 && (pfd[1].revents & (POLLIN | POLLHUP))) {
            long periods;
            if (fscanf(clock_in, "%ld", &periods) != 1)
                return 0;                  /* the clock's owner is gone */
            for (long i = 0; i < periods; i++)
                tick(1);                   /* one period at a time, as the wall clock does */
            fprintf(link_out, "K %ld\n", periods);
            fflush(link_out);
        }
        if (ready > 0 && (pfd[0].revents & (POLLIN | POLLHUP | POLLERR))) {
            char buf[512];
            ssize_t n = read(0, buf, sizeof buf);
            if (n <= 0 && !(n < 0 && (errno == EINTR || errno == EAGAIN)))
                return 0;                  /* EOF or EIO: the serial line is gone */
            for (ssize_t i = 0; i < n; i++) {
                if (buf[i] == BARRIER) {
                    fputs("Y\n", link_out);
                    fflush(link_out);
                    continue;
                }
                rig_core_feed(&core, buf[i]);
                if (core.rephase) {
                    core.rephase = 0;
                    deadline = now_s() + period;
                }
            }
        }
        if (trickling)
            write_all("xxxxxxxxxxxxxxxx", 16);
        rig_core_poll(&core);
        double now = now_s();
        if (lockstep && core.state == RIG_RUN && core.commanded) {
            tick(1);
            deadline = now + period;
        } else if (now >= deadline) {
            uint32_t elapsed = 1u + (uint32_t)((now - deadline) / period);
            tick(elapsed);
            deadline += elapsed * period;
        }
    }
}
