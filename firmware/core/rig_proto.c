#include "rig_proto.h"

#include "rig_crc.h"

static int hex_value(char ch)
{
    if (ch >= '0' && ch <= '9')
        return ch - '0';
    if (ch >= 'A' && ch <= 'F')
        return ch - 'A' + 10;
    return -1;
}

/* a plain decimal integer in s[0..n): "0" or -?[1-9][0-9]{0,9} with |v| <= 2^31 - 1 */
static int parse_int(const char *s, size_t n, int32_t *value)
{
    size_t i = 0;
    int negative = 0;
    uint32_t v = 0;
    if (n == 0)
        return 0;
    if (s[0] == '-') {
        negative = 1;
        i = 1;
    }
    if (i == n || n - i > 10 || s[i] < '0' || s[i] > '9')
        return 0;
    if (s[i] == '0')
        return n == 1 ? (*value = 0, 1) : 0;   /* no leading zeros, no "-0" */
    for (; i < n; i++) {
        if (s[i] < '0' || s[i] > '9')
            return 0;
        uint32_t digit = (uint32_t)(s[i] - '0');
        if (v > (2147483647u - digit) / 10u)
            return 0;
        v = v * 10u + digit;
    }
    *value = negative ? -(int32_t)v : (int32_t)v;
    return 1;
}

int rig_parse(const char *line, size_t n, rig_msg *out)
{
    rig_msg m;
    size_t start, end, body;
    uint16_t crc = 0;
    int field = 0;

    if (n + 1 > RIG_LINE_MAX || n < 9)          /* shortest frame: "0 Z *XXXX" */
        return RIG_BAD_LENGTH;
    for (size_t i = 0; i < n; i++)
        if ((uint8_t)line[i] < 0x20 || (uint8_t)line[i] > 0x7E)
            return RIG_BAD_CHAR;
    body = n - 6;
    if (line[body] != ' ' || line[body + 1] != '*')
        return RIG_BAD_CRC;
    for (size_t i = body + 2; i < n; i++) {
        int h = hex_value(line[i]);
        if (h < 0)
            return RIG_BAD_CRC;
        crc = (uint16_t)((crc << 4) | (uint16_t)h);
    }
    if (crc != rig_crc16(line, body))
        return RIG_BAD_CRC;

    m.nargs = 0;
    for (start = 0; start <= body; start = end + 1) {
        end = start;
        while (end < body && line[end] != ' ')
            end++;
        if (end == start)                     /* empty field: leading, trailing or double space */
            return RIG_BAD_FORMAT;
        size_t len = end - start;
        if (field == 0) {                     /* sequence number */
            int32_t seq;
            if (line[start] == '-' || !parse_int(line + start, len, &seq) || seq > 65535)
                return RIG_BAD_FORMAT;
            m.seq = (uint16_t)seq;
        } else if (field == 1) {              /* code */
            char c = line[start];
            if (len != 1 || !((c >= 'A' && c <= 'Z') || c == '?'))
                return RIG_BAD_FORMAT;
            m.code = c;
        } else {
            if (m.nargs == RIG_MAX_ARGS)
                return RIG_BAD_FORMAT;
            if (!parse_int(line + start, len, &m.arg[m.nargs]))
                return RIG_BAD_NUMBER;
            m.nargs++;
        }
        field++;
        if (end == body)
            break;
    }
    if (field < 2)
        return RIG_BAD_FORMAT;
    *out = m;
    return RIG_OK;
}

static size_t put_int(char *buf, int32_t value)
{
    char digits[11];
    size_t n = 0, len = 0;
    uint32_t v = value < 0 ? (uint32_t)0 - (uint32_t)value : (uint32_t)value;
    if (value < 0)
        buf[len++] = '-';
    do {
        digits[n++] = (char)('0' + v % 10u);
        v /= 10u;
    } while (v);
    while (n)
        buf[len++] = digits[--n];
    return len;
}

size_t rig_format(char *buf, uint16_t seq, char code, uint8_t nargs, const int32_t *args)
{
    static const char hex[] = "0123456789ABCDEF";
    size_t len = put_int(buf, seq);
    uint16_t crc;
    buf[len++] = ' ';
    buf[len++] = code;
    for (uint8_t i = 0; i < nargs && i < RIG_MAX_ARGS; i++) {
        buf[len++] = ' ';
        len += put_int(buf + len, args[i]);
    }
    crc = rig_crc16(buf, len);
    buf[len++] = ' ';
    buf[len++] = '*';
    for (int shift = 12; shift >= 0; shift -= 4)
        buf[len++] = hex[(crc >> shift) & 0xF];
    buf[len++] = '\n';
    return len;
}
