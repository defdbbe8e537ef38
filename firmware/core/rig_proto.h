/* Protocol v2 frames: parse and format one line (docs/rig-protocol.md).
 *
 *   line  = body " *" crc "\n"        crc: 4 upper-case hex digits, CRC-16/CCITT-FALSE of body
 *   body  = seq " " code *(" " int)   at most RIG_MAX_ARGS (4) ints, single spaces only
 *   seq   = "0" | [1-9][0-9]{0,4}     0 ... 65535
 *   code  = one character of [A-Z?]
 *   int   = "0" | "-"? [1-9][0-9]{0,9}   |value| <= 2147483647
 *
 * A line is at most RIG_LINE_MAX bytes with its "\n". Nothing else is a frame. */
#ifndef RIG_PROTO_H
#define RIG_PROTO_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define RIG_VERSION 2
#define RIG_LINE_MAX 64
#define RIG_MAX_ARGS 4

typedef struct {
    uint16_t seq;
    char code;
    uint8_t nargs;
    int32_t arg[RIG_MAX_ARGS];
} rig_msg;

/* why a line was refused (the reason field of "E 9 <count> <reason>") */
enum rig_bad {
    RIG_OK = 0,
    RIG_BAD_LENGTH = 1,   /* longer than RIG_LINE_MAX, or too short to hold a frame */
    RIG_BAD_CHAR = 2,     /* a byte outside printable ASCII 0x20..0x7E */
    RIG_BAD_CRC = 3,      /* no " *XXXX" trailer, or the CRC does not match */
    RIG_BAD_FORMAT = 4,   /* fields: spacing, sequence number, code, too many fields */
    RIG_BAD_NUMBER = 5,   /* a field that is not a plain bounded decimal integer */
    RIG_BAD_SEQ = 6,      /* valid frame, repeated or out-of-order sequence number */
    RIG_BAD_COMMAND = 7   /* valid frame, unknown code or wrong number of fields */
};

/* Parse line[0..n) (without its "\n") into *out; returns RIG_OK or a rig_bad reason.
 * *out is written only on RIG_OK. */
int rig_parse(const char *line, size_t n, rig_msg *out);

/* Write the frame "seq code args... *CRC\n" into buf (at least RIG_LINE_MAX bytes);
 * returns its length including the "\n". */
size_t rig_format(char *buf, uint16_t seq, char code, uint8_t nargs, const int32_t *args);

#ifdef __cplusplus
}
#endif

#endif
