/* CRC-16/CCITT-FALSE: polynomial 0x1021, initial value 0xFFFF, no reflection, no final XOR.
 * Check value: rig_crc16("123456789", 9) == 0x29B1 (docs/rig-protocol.md, "Frame"). */
#ifndef RIG_CRC_H
#define RIG_CRC_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

uint16_t rig_crc16(const char *data, size_t n);

#ifdef __cplusplus
}
#endif

#endif
