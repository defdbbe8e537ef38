/* The Arduino build of the firmware on simavr's ATmega328P: host frames in, device frames out.
 *
 * Usage: rigsim <frictionlab_rig.elf> <milliseconds> [estop]   (host bytes on stdin)
 * The stdin bytes are fed to UART0 one every 2000 cycles (slower than 115200 baud) from
 * 5 ms of simulated time on; everything the firmware sends on UART0 goes to stdout. The
 * e-stop input (D4) is driven low (released) from 2 ms on unless "estop" is given: at
 * power-up it reads high (its pull-up), so the firmware starts latched and needs "A". Runs for <milliseconds>
 * of simulated time at 16 MHz; "t_us <time>" on stderr when each output line ends. Build: cc -I/usr/include/simavr rigsim.c -lsimavr */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "avr_ioport.h"
#include "avr_uart.h"
#include "sim_avr.h"
#include "sim_elf.h"

static avr_t *avr;

/* every byte to stdout; at each newline, the simulated time in µs to stderr */
static void uart_out(struct avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    (void)param;
    putchar((int)(value & 0xFF));
    if ((value & 0xFF) == '\n')
        fprintf(stderr, "t_us %.1f\n", (double)avr->cycle / 16.0);
}

int main(int argc, char **argv)
{
    elf_firmware_t firmware;
    static unsigned char input[1 << 16];
    size_t n_input = 0, fed = 0;
    if (argc < 3) {
        fprintf(stderr, "usage: rigsim <elf> <milliseconds> [estop]\n");
        return 2;
    }
    memset(&firmware, 0, sizeof firmware);
    int saved_stdout = dup(1);            /* simavr's loader talks on stdout: send it to stderr */
    dup2(2, 1);
    int loaded = elf_read_firmware(argv[1], &firmware);
    fflush(stdout);
    dup2(saved_stdout, 1);
    close(saved_stdout);
    if (loaded != 0) {
        fprintf(stderr, "rigsim: cannot read %s\n", argv[1]);
        return 2;
    }
    n_input = fread(input, 1, sizeof input, stdin);
    avr = avr_make_mcu_by_name("atmega328p");
    if (!avr) {
        fprintf(stderr, "rigsim: no atmega328p in this simavr\n");
        return 2;
    }
    avr_init(avr);
    avr->frequency = 16000000;
    avr_load_firmware(avr, &firmware);
    avr->log = 0;

    uint32_t flags = 0;                   /* no stdio echo of the UART by simavr itself */
    avr_ioctl(avr, AVR_IOCTL_UART_GET_FLAGS('0'), &flags);
    flags &= ~AVR_UART_FLAG_STDIO;
    avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS('0'), &flags);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT),
                            uart_out, NULL);
    avr_irq_t *uart_in = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT);
    int estop = argc > 3 && !strcmp(argv[3], "estop");
    avr_irq_t *estop_pin = avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('D'), 4);
    int released = 0;

    avr_cycle_count_t end = (avr_cycle_count_t)(atof(argv[2]) * 16000.0);
    avr_cycle_count_t next_byte = 5 * 16000;
    while (avr->cycle < end) {
        int state = avr_run(avr);
        if (state == cpu_Done || state == cpu_Crashed) {
            fprintf(stderr, "rigsim: the firmware stopped (state %d)\n", state);
            return 1;
        }
        if (!estop && !released && avr->cycle >= 2 * 16000) {
            avr_raise_irq(estop_pin, 0);
            released = 1;
        }
        if (fed < n_input && avr->cycle >= next_byte) {
            avr_raise_irq(uart_in, input[fed++]);
            next_byte = avr->cycle + 2000;
        }
    }
    fflush(stdout);
    return 0;
}
