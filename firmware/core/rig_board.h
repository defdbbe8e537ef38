/* The board layer: what the portable core needs from the hardware (or its emulation).
 * The Arduino sketch (firmware/arduino) and the host emulator (firmware/host) implement it. */
#ifndef RIG_BOARD_H
#define RIG_BOARD_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* send one complete line (its "\n" included) to the host */
void rig_board_send(const char *line, size_t n);
/* apply the output voltage in microvolts (already clamped by the core); 0 = bridge disabled */
void rig_board_output(int32_t microvolts);
/* the encoder count (quadrature counts, signed, relative to the last rig_board_encoder_zero) */
int32_t rig_board_encoder(void);
void rig_board_encoder_zero(void);
/* 1 while the e-stop input is active (pressed, or its wire broken) */
int rig_board_estop(void);

#ifdef __cplusplus
}
#endif

#endif
