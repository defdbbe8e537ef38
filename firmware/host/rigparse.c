/* The firmware's frame parser as a filter, for the differential tests against the host's
 * parser (tests/test_firmware.py): one verdict line per input line.
 *   OK <seq> <code> <args...>     or     BAD <reason>         (reason: enum rig_bad)
 * Input lines are split on "\n" only; any other byte is passed to rig_parse as it is. */
#include <stdio.h>
#include <stdlib.h>

#include "rig_proto.h"

int main(void)
{
    static char line[1 << 16];
    size_t n = 0;
    int ch;
    while ((ch = getchar()) != EOF) {
        if (ch != '\n') {
            if (n < sizeof line)
                line[n++] = (char)ch;
            else
                n = sizeof line;           /* far too long: the verdict is "length" anyway */
            continue;
        }
        rig_msg m;
        int verdict = rig_parse(line, n, &m);
        if (verdict != RIG_OK) {
            printf("BAD %d\n", verdict);
        } else {
            printf("OK %u %c", (unsigned)m.seq, m.code);
            for (int i = 0; i < m.nargs; i++)
                printf(" %ld", (long)m.arg[i]);
            putchar('\n');
        }
        fflush(stdout);
        n = 0;
    }
    return 0;
}
