#include "rig_core.h"

#include "rig_board.h"

static void send(rig_core *c, char code, uint8_t nargs, const int32_t *args)
{
    char buf[RIG_LINE_MAX];
    size_t n = rig_format(buf, c->tx_seq++, code, nargs, args);
    rig_board_send(buf, n);
}

static void send_error(rig_core *c, int32_t code, int32_t value, uint8_t with_value)
{
    int32_t args[2] = {code, value};
    send(c, 'E', (uint8_t)(1 + with_value), args);
}

static void set_output(rig_core *c, int32_t uv)
{
    if (uv != c->output_uv) {
        c->output_uv = uv;
        rig_board_output(uv);
    }
}

/* zero the output and leave the stream (the safe state of docs/rig-protocol.md) */
static void safe(rig_core *c)
{
    c->command_uv = 0;
    set_output(c, 0);
    if (c->state == RIG_RUN)
        c->state = RIG_IDLE;
}

static void latch_estop(rig_core *c)
{
    safe(c);
    c->state = RIG_ESTOP;
    send_error(c, RIG_E_ESTOP, 0, 0);
}

/* the command, unless a soft limit blocks motion further into it (retreat is allowed) */
static uint8_t apply_command(rig_core *c)
{
    int32_t counts = rig_board_encoder();
    int32_t uv = c->command_uv;
    uint8_t blocked = (counts >= c->limit_hi && uv > 0) || (counts <= c->limit_lo && uv < 0);
    set_output(c, blocked ? 0 : uv);
    return blocked;
}

static void sample(rig_core *c, uint8_t late)
{
    int32_t args[3];
    uint8_t blocked = apply_command(c);
    args[0] = (int32_t)(c->tick & 0x7FFFFFFFu);
    args[1] = rig_board_encoder();
    args[2] = (int32_t)((blocked ? RIG_FLAG_LIMIT : 0u) | (c->clamped ? RIG_FLAG_CLAMP : 0u)
                        | (late ? RIG_FLAG_LATE : 0u));
    send(c, 'D', 3, args);
    c->commanded = 0;
}

void rig_core_init(rig_core *c, int32_t counts_per_rev, int32_t period_us, int32_t vmax_uv)
{
    rig_core zero = {0};
    *c = zero;
    c->counts_per_rev = counts_per_rev;
    c->period_us = period_us;
    c->vmax_uv = vmax_uv;
    c->state = rig_board_estop() ? RIG_ESTOP : RIG_IDLE;
    c->watchdog = RIG_WATCHDOG_DEFAULT;
    c->limit_lo = -2147483647;
    c->limit_hi = 2147483647;
    rig_board_output(0);
}

static int expected_args(char code)
{
    switch (code) {
    case 'R': case 'Z': case 'X': case 'A': case 'Q':
        return 0;
    case 'H': case 'W': case 'S': case 'U':
        return 1;
    case 'L':
        return 2;
    default:
        return -1;
    }
}

static void refuse_bad(rig_core *c, int reason)
{
    int32_t args[3];
    c->bad_lines++;
    if (c->on_bad)
        c->on_bad(reason);
    args[0] = RIG_E_BAD_LINE;
    args[1] = (int32_t)(c->bad_lines & 0x7FFFFFFFu);
    args[2] = reason;
    send(c, 'E', 3, args);
}

static void handle(rig_core *c, const rig_msg *m)
{
    const int32_t *a = m->arg;
    if (m->code == 'H') {                 /* handshake: resynchronises the host's sequence */
        c->rx_seq = m->seq;
        c->rx_synced = 1;
    } else {
        uint16_t gap = (uint16_t)(m->seq - c->rx_seq);
        if (!c->rx_synced || gap == 0 || gap >= 32768u) {
            refuse_bad(c, RIG_BAD_SEQ);
            return;
        }
        c->rx_seq = m->seq;
        if (gap > 1) {
            c->lost_lines += (uint32_t)(gap - 1u);
            send_error(c, RIG_E_LOST, (int32_t)(c->lost_lines & 0x7FFFFFFFu), 1);
        }
    }
    if (expected_args(m->code) != (int)m->nargs) {
        refuse_bad(c, RIG_BAD_COMMAND);
        return;
    }
    if (c->on_accept)
        c->on_accept(m);
    switch (m->code) {
    case 'H': {
        int32_t hello[4] = {RIG_VERSION, c->counts_per_rev, c->period_us, c->vmax_uv};
        safe(c);
        if (a[0] != RIG_VERSION)
            send_error(c, RIG_E_VERSION, RIG_VERSION, 1);
        else
            send(c, 'H', 4, hello);
        return;
    }
    case 'Z':
        safe(c);
        return;
    case 'X':
        latch_estop(c);
        return;
    case 'A':
        if (c->state == RIG_ESTOP) {
            if (rig_board_estop()) {
                send_error(c, RIG_E_ESTOP, 0, 0);
                return;
            }
            c->state = RIG_IDLE;
        }
        send(c, 'A', 0, a);
        return;
    case 'Q': {
        int32_t args[3] = {c->state, (int32_t)(c->bad_lines & 0x7FFFFFFFu),
                           (int32_t)(c->watchdog_trips & 0x7FFFFFFFu)};
        send(c, 'Q', 3, args);
        return;
    }
    default:
        break;
    }
    if (c->state == RIG_ESTOP) {
        send_error(c, RIG_E_ESTOP, 0, 0);
        return;
    }
    if (m->code == 'U') {
        if (c->state != RIG_RUN) {
            send_error(c, RIG_E_STATE, c->state, 1);
            return;
        }
        c->clamped = a[0] > c->vmax_uv || a[0] < -c->vmax_uv;
        c->command_uv = a[0] > c->vmax_uv ? c->vmax_uv : a[0] < -c->vmax_uv ? -c->vmax_uv : a[0];
        c->since_command = 0;
        c->commanded = 1;
        apply_command(c);
        return;
    }
    if (c->state != RIG_IDLE) {              /* R, W, L, S configure an idle device only */
        send_error(c, RIG_E_STATE, c->state, 1);
        return;
    }
    switch (m->code) {
    case 'R':
        rig_board_encoder_zero();
        c->tick = 0;
        break;
    case 'W':
        if (a[0] < 1 || a[0] > RIG_WATCHDOG_MAX) {
            send_error(c, RIG_E_ARG, 0, 0);
            return;
        }
        c->watchdog = (uint16_t)a[0];
        break;
    case 'L':
        if (a[0] >= a[1]) {
            send_error(c, RIG_E_ARG, 0, 0);
            return;
        }
        c->limit_lo = a[0];
        c->limit_hi = a[1];
        break;
    case 'S':
        if (a[0] != c->period_us) {
            send_error(c, RIG_E_PERIOD, c->period_us, 1);
            return;
        }
        c->state = RIG_RUN;
        c->tick = 0;
        c->since_command = 0;
        c->command_uv = 0;
        c->clamped = 0;
        c->rephase = 1;
        send(c, 'S', 1, a);
        sample(c, 0);
        break;
    default:
        break;
    }
}

void rig_core_feed(rig_core *c, char byte)
{
    if (byte != '\n') {
        if (c->rx_len < RIG_LINE_MAX - 1)
            c->rx[c->rx_len++] = byte;
        else
            c->rx_overflow = 1;
        return;
    }
    if (c->rx_overflow) {
        refuse_bad(c, RIG_BAD_LENGTH);
    } else {
        rig_msg m;
        int verdict = rig_parse(c->rx, c->rx_len, &m);
        if (verdict != RIG_OK)
            refuse_bad(c, verdict);
        else
            handle(c, &m);
    }
    c->rx_len = 0;
    c->rx_overflow = 0;
}

void rig_core_tick(rig_core *c, uint32_t elapsed)
{
    rig_core_poll(c);
    if (c->state != RIG_RUN || elapsed == 0)
        return;
    c->tick += elapsed;
    c->since_command = (uint16_t)(c->since_command + (elapsed > 1000u ? 1000u : elapsed));
    if (c->since_command >= c->watchdog) {
        safe(c);
        c->watchdog_trips++;
        send_error(c, RIG_E_WATCHDOG, c->watchdog, 1);
        return;
    }
    sample(c, !c->commanded);
}

void rig_core_poll(rig_core *c)
{
    if (c->state != RIG_ESTOP && rig_board_estop())
        latch_estop(c);
}
