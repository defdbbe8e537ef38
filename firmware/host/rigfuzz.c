/* A mutation fuzzer of the whole device core (no libFuzzer needed): valid host frames are
 * mutated at random (bit flips, byte changes, insertions, deletions, duplications,
 * splices, truncations, random bytes) and fed byte by byte to rig_core_feed with a stub
 * board. Checked after every line:
 *   - a line the parser refuses never changes the device's state, output or settings;
 *   - the output never exceeds +-vmax, and is 0 unless streaming;
 *   - a soft limit is never driven further into.
 * Prints "lines <n> bad <n> accepted <n> output_changes <n>"; exit status 1 on a violation.
 * Usage: rigfuzz [iterations] [seed]   (build it with -fsanitize=address,undefined) */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "rig_board.h"
#include "rig_core.h"

static int32_t output_uv, encoder;
static int estop;
static long output_changes;

void rig_board_send(const char *line, size_t n) { (void)line; (void)n; }
void rig_board_output(int32_t uv) { output_uv = uv; output_changes++; }
int32_t rig_board_encoder(void) { return encoder; }
void rig_board_encoder_zero(void) { encoder = 0; }
int rig_board_estop(void) { return estop; }

static uint64_t rng_state;
static uint32_t rnd(void)
{
    rng_state = rng_state * 6364136223846793005ULL + 1442695040888963407ULL;
    return (uint32_t)(rng_state >> 33);
}

static const char codes[] = "HZRWLSUXAQ?DE";

static size_t valid_line(char *buf, uint16_t seq)
{
    int32_t args[4];
    char code = codes[rnd() % 10];
    uint8_t nargs = 0;
    switch (code) {
    case 'H': args[0] = rnd() % 8 ? 2 : 1; nargs = 1; break;
    case 'W': args[0] = (int32_t)(rnd() % 1100); nargs = 1; break;
    case 'S': args[0] = rnd() % 4 ? 4000 : (int32_t)rnd(); nargs = 1; break;
    case 'U': args[0] = (int32_t)(rnd() % 40000001u) - 20000000; nargs = 1; break;
    case 'L': args[0] = -(int32_t)(rnd() % 2000); args[1] = (int32_t)(rnd() % 2000); nargs = 2;
              break;
    default: break;
    }
    return rig_format(buf, seq, code, nargs, args);
}

static size_t mutate(char *buf, size_t n, size_t cap)
{
    int rounds = 1 + (int)(rnd() % 3);
    for (int r = 0; r < rounds; r++) {
        size_t at = n ? rnd() % n : 0;
        switch (rnd() % 8) {
        case 0: if (n) buf[at] ^= (char)(1u << (rnd() % 8)); break;             /* bit flip */
        case 1: if (n) buf[at] = (char)(rnd() % 256); break;                    /* byte */
        case 2: if (n) buf[at] = " 0123456789-+*eE.\t_ABCDEFUZ"[rnd() % 28]; break;
        case 3: if (n + 1 < cap) { memmove(buf + at + 1, buf + at, n - at); buf[at] = (char)"0 -9*\t"[rnd() % 6]; n++; } break;
        case 4: if (n) { memmove(buf + at, buf + at + 1, n - at - 1); n--; } break;  /* delete */
        case 5: n = at; break;                                                  /* truncate */
        case 6: { size_t len = rnd() % 8; if (n + len < cap && at + len <= n) { memmove(buf + at + len, buf + at, n - at); n += len; } } break;
        default: { size_t len = 1 + rnd() % 200; if (n + len < cap) { for (size_t i = 0; i < len; i++) buf[n + i] = (char)(rnd() % 128); n += len; } } break;
        }
    }
    return n;
}

static int same_settings(const rig_core *a, const rig_core *b)
{
    return a->state == b->state && a->command_uv == b->command_uv && a->output_uv == b->output_uv
           && a->watchdog == b->watchdog && a->limit_lo == b->limit_lo
           && a->limit_hi == b->limit_hi && a->tick == b->tick && a->rx_seq == b->rx_seq;
}

int main(int argc, char **argv)
{
    long iterations = argc > 1 ? atol(argv[1]) : 200000;
    rng_state = argc > 2 ? strtoull(argv[2], NULL, 10) : 1;
    rig_core core;
    long lines = 0, accepted = 0, violations = 0;
    uint16_t seq = 0;
    rig_core_init(&core, 8000, 4000, 10000000);
    for (long it = 0; it < iterations; it++) {
        char buf[1024];
        size_t n = valid_line(buf, seq) - 1;        /* without its "\n" */
        int mutated = rnd() % 4 != 0;
        if (mutated)
            n = mutate(buf, n, sizeof buf - 1);
        for (size_t i = 0; i < n; i++)              /* a mutation may add newlines: strip */
            if (buf[i] == '\n')
                buf[i] = ' ';
        rig_msg m;
        int verdict = rig_parse(buf, n, &m);
        rig_core before = core;
        uint32_t bad_before = core.bad_lines;
        for (size_t i = 0; i < n; i++)
            rig_core_feed(&core, buf[i]);
        rig_core_feed(&core, '\n');
        lines++;
        if (verdict != RIG_OK) {
            if (!same_settings(&before, &core) || core.bad_lines != bad_before + 1) {
                fprintf(stderr, "violation: a refused line (reason %d) changed the device: %.*s\n",
                        verdict, (int)(n > 80 ? 80 : n), buf);
                violations++;
            }
        } else {
            accepted++;
            seq = (uint16_t)(m.seq + 1);
        }
        if (rnd() % 3 == 0) {                      /* time passes, the shaft moves */
            encoder += (int32_t)(rnd() % 41) - 20;
            estop = rnd() % 500 == 0;
            rig_core_tick(&core, 1 + (rnd() % 8 == 0));
        }
        if (output_uv > core.vmax_uv || output_uv < -core.vmax_uv
            || (core.state != RIG_RUN && output_uv != 0)
            || (encoder >= core.limit_hi && output_uv > 0)
            || (encoder <= core.limit_lo && output_uv < 0)) {
            fprintf(stderr, "violation: output %ld uV in state %d at encoder %ld\n",
                    (long)output_uv, core.state, (long)encoder);
            violations++;
        }
        if (rnd() % 50 == 0)
            seq = (uint16_t)rnd();                 /* out of order, repeated or a gap */
    }
    printf("lines %ld bad %ld accepted %ld output_changes %ld device_bad_lines %lu\n", lines,
           lines - accepted, accepted, output_changes, (unsigned long)core.bad_lines);
    return violations ? 1 : 0;
}
