/* The rig's device logic, portable C99 (docs/rig-protocol.md; firmware/README.md).
 *
 * The board layer feeds serial bytes with rig_core_feed, calls rig_core_tick once per sample
 * period (with the number of periods elapsed, > 1 after an overrun) and rig_core_poll often;
 * the core answers through rig_board.h. States:
 *
 *   IDLE   output 0, not streaming (power-up, after Z, after a watchdog trip, after A)
 *   RUN    streaming one sample per period, U accepted
 *   ESTOP  output 0, latched by the e-stop input or X; only A clears it, and only once the
 *          input is released
 */
#ifndef RIG_CORE_H
#define RIG_CORE_H

#include <stdint.h>

#include "rig_proto.h"

#ifdef __cplusplus
extern "C" {
#endif

enum rig_state { RIG_IDLE = 0, RIG_RUN = 1, RIG_ESTOP = 2 };

/* error codes of "E <code> ..." lines */
enum rig_error {
    RIG_E_WATCHDOG = 1,   /* E 1 <W>: no U for W periods; output zeroed, streaming stopped */
    RIG_E_ESTOP = 2,      /* E 2: e-stop latched (or still active at A); output zeroed */
    RIG_E_STATE = 3,      /* E 3 <state>: the command is not allowed in this state */
    RIG_E_PERIOD = 4,     /* E 4 <period_us>: S asked for another period than the device's */
    RIG_E_ARG = 5,        /* E 5: an argument out of range */
    RIG_E_VERSION = 8,    /* E 8 <version>: H asked for a version this device does not speak */
    RIG_E_BAD_LINE = 9,   /* E 9 <count> <reason>: a host line was dropped (reason: rig_bad) */
    RIG_E_LOST = 10       /* E 10 <count>: host sequence numbers skipped (lines lost) */
};

/* sample flags (the last field of "D <tick> <counts> <flags>") */
#define RIG_FLAG_LIMIT 1u     /* a soft over-travel limit blocks the commanded direction */
#define RIG_FLAG_CLAMP 2u     /* the command was clamped to +-vmax */
#define RIG_FLAG_LATE 4u      /* no U arrived for the previous sample */

#define RIG_WATCHDOG_DEFAULT 3u
#define RIG_WATCHDOG_MAX 1000

typedef struct rig_core rig_core;
struct rig_core {
    /* the board's constants */
    int32_t counts_per_rev;
    int32_t period_us;
    int32_t vmax_uv;
    /* state */
    uint8_t state;
    uint16_t tx_seq;
    uint16_t rx_seq;
    uint8_t rx_synced;
    uint32_t tick;
    uint16_t watchdog;
    uint16_t since_command;
    uint8_t commanded;       /* a U arrived since the last sample */
    uint8_t clamped;
    int32_t limit_lo, limit_hi;
    int32_t command_uv;      /* the host's last U, clamped to +-vmax */
    int32_t output_uv;       /* what the board applies now */
    /* counters */
    uint32_t bad_lines;
    uint32_t lost_lines;
    uint32_t watchdog_trips;
    /* line assembly */
    char rx[RIG_LINE_MAX];
    uint8_t rx_len;
    uint8_t rx_overflow;
    /* optional hook, called for every valid in-sequence host frame before its state check
       (the emulator's log); may be NULL */
    void (*on_accept)(const rig_msg *msg);
    /* optional hook, called for every dropped host line with its rig_bad reason; may be NULL */
    void (*on_bad)(int reason);
    /* set when S started a stream: the board restarts its sample clock from now */
    uint8_t rephase;
};

void rig_core_init(rig_core *c, int32_t counts_per_rev, int32_t period_us, int32_t vmax_uv);
void rig_core_feed(rig_core *c, char byte);
void rig_core_tick(rig_core *c, uint32_t elapsed);
void rig_core_poll(rig_core *c);

#ifdef __cplusplus
}
#endif

#endif
