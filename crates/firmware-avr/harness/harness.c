/*
 * simavr test harness for the Touchline ATmega328P firmware.
 *
 * Loads the ELF into simavr's ATmega328P at 16 MHz, plays the radio (answers
 * the AT set-up, feeds radio packets on USART0 at 115200-baud byte spacing),
 * models the wheels (quadrature encoder edges on PC0..PC3 at a speed
 * proportional to the motor PWM: 255 = 1 m/s, 698 um per count), samples the
 * actuator pins every 0.1 ms, and checks acks and pin activity.
 *
 * Usage: harness FIRMWARE.elf [ROBOT_ID [BSS_END_HEX]]
 * (BSS_END_HEX: data-space address of the end of the statics, e.g. from
 * `avr-nm firmware.elf | grep __bss_end`; enables the stack margin check.)
 * Prints one line per check ("ok"/"FAIL"), the measurements, and a final
 * "N passed, N failed"; exits 1 if any check failed.
 */
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <avr_ioport.h>
#include <avr_uart.h>
#include <sim_avr.h>
#include <sim_cycle_timers.h>
#include <sim_elf.h>
#include <sim_irq.h>

#define F_CPU 16000000ULL
#define MS(x) ((avr_cycle_count_t)((x) * (F_CPU / 1000)))
/* 10 bits per byte at the AVR's real 117647 baud (U2X, UBRR 16): 1360 cycles. */
#define BYTE_CYCLES 1360
#define SAMPLE_CYCLES 1600 /* 0.1 ms */
#define TICKS_PER_S_FULL (1000000.0 / 698.0) /* 1 m/s at PWM 255 */
#define UM_PER_TICK 698.0

/* Data-space addresses (ATmega328P datasheet, register summary). */
#define A_PORTB 0x25
#define A_PORTC 0x28
#define A_PORTD 0x2B
#define A_OCR1AL 0x88
#define A_OCR1BL 0x8A
#define A_OCR2B 0xB4

static int passed, failed;
static void check(int ok, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    printf("%s  ", ok ? "ok  " : "FAIL");
    vprintf(fmt, ap);
    printf("\n");
    va_end(ap);
    if (ok)
        passed++;
    else
        failed++;
}

/* ------------------------------------------------------------ protocol */
static const char B64[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
static int b64val(char c)
{
    const char *p = strchr(B64, c);
    return (p && c) ? (int)(p - B64) : -1;
}
static void b64enc(const uint8_t *in, int n, char *out)
{
    int bits = 0, acc = 0, o = 0;
    for (int i = 0; i < n; i++) {
        acc = (acc << 8) | in[i];
        bits += 8;
        while (bits >= 6) {
            bits -= 6;
            out[o++] = B64[(acc >> bits) & 63];
        }
    }
    if (bits > 0)
        out[o++] = B64[(acc << (6 - bits)) & 63];
    out[o] = 0;
}
static void checksum(const char *s, char out[3])
{
    int e = 0, od = 0;
    for (int i = 0; s[i]; i++) {
        int v = b64val(s[i]);
        if (i % 2 == 0)
            e ^= v;
        else
            od ^= v;
    }
    out[0] = B64[e & 63];
    out[1] = B64[od & 63];
    out[2] = 0;
}
/* Build "<to><from><b64(data)><ck>\r\n"; returns the checksum in ck. */
static void make_packet(char to, char from, const uint8_t *data, int n, char *out, char ck[3])
{
    char body[128];
    body[0] = to;
    body[1] = from;
    b64enc(data, n, body + 2);
    checksum(body, ck);
    sprintf(out, "%s%s\r\n", body, ck);
}

/* ------------------------------------------------------------ simulator */
static avr_t *avr;
static char robot = '2';
static const char *elf_path;
static avr_irq_t *uart_in;
static avr_irq_t *pc_irq[4];

static void no_sleep(avr_t *a, avr_cycle_count_t how_long)
{
    (void)a;
    (void)how_long; /* run as fast as possible, not in real time */
}

/* Bytes the AVR sent, with the cycle of each UDR write. */
#define TXMAX 8192
static uint8_t tx[TXMAX];
static avr_cycle_count_t tx_cycle[TXMAX];
static int tx_n;

/* Bytes to feed the AVR, one per byte time. */
static uint8_t inq[4096];
static int in_head, in_tail, feeding;
static avr_cycle_count_t last_in_cycle;
static avr_cycle_count_t feed_cb(avr_t *a, avr_cycle_count_t when, void *p)
{
    (void)a;
    (void)p;
    if (in_head == in_tail) {
        feeding = 0;
        return 0;
    }
    avr_raise_irq(uart_in, inq[in_tail++]);
    last_in_cycle = when;
    return when + BYTE_CYCLES;
}
static void send_bytes(const char *s, int n)
{
    for (int i = 0; i < n; i++)
        inq[in_head++] = (uint8_t)s[i];
    if (!feeding) {
        feeding = 1;
        avr_cycle_timer_register(avr, 1, feed_cb, NULL);
    }
}
static void send_str(const char *s) { send_bytes(s, (int)strlen(s)); }

/* The radio in command mode: answer "OK\r" 2 ms after the guard and after
 * each CR, until ATDN. */
static int radio_answers = 1, radio_in_cmd = 0, radio_done = 0;
static char radio_line[128];
static int radio_line_n;
static char radio_log[1024]; /* everything the AVR sent to the radio in command mode */
static avr_cycle_count_t ok_cb(avr_t *a, avr_cycle_count_t when, void *p)
{
    (void)a;
    (void)when;
    (void)p;
    send_str("OK\r");
    return 0;
}
static const char *guard = "~~~";
static void uart_out_cb(struct avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    (void)param;
    uint8_t b = (uint8_t)value;
    if (tx_n < TXMAX) {
        tx[tx_n] = b;
        tx_cycle[tx_n] = avr->cycle;
        tx_n++;
    }
    if (radio_done)
        return;
    size_t L = strlen(radio_log);
    if (L + 1 < sizeof radio_log) {
        radio_log[L] = (char)b;
        radio_log[L + 1] = 0;
    }
    if (radio_line_n + 1 < (int)sizeof radio_line)
        radio_line[radio_line_n++] = (char)b;
    radio_line[radio_line_n] = 0;
    if (!radio_in_cmd) {
        if (strstr(radio_line, guard)) {
            radio_in_cmd = 1;
            radio_line_n = 0;
            if (radio_answers)
                avr_cycle_timer_register(avr, MS(2), ok_cb, NULL);
        }
    } else if (b == '\r') {
        if (strcmp(radio_line, "ATDN\r") == 0)
            radio_done = 1;
        radio_line_n = 0;
        if (radio_answers)
            avr_cycle_timer_register(avr, MS(2), ok_cb, NULL);
    }
}

/* ------------------------------------------------------------ pins */
typedef struct {
    int left, right; /* signed PWM; 0 coast */
    int lbrake, rbrake;
    int kick;
    int grab; /* 0 stop, 1 open, -1 close (with pwm) */
    int grab_pwm;
    int led;
} pins_t;
static pins_t read_pins(void)
{
    uint8_t pb = avr->data[A_PORTB], pd = avr->data[A_PORTD];
    pins_t s;
    memset(&s, 0, sizeof s);
    int l1 = !!(pd & 0x80), l2 = !!(pb & 0x08), r1 = !!(pb & 0x10), r2 = !!(pd & 0x04);
    int lp = avr->data[A_OCR1AL], rp = avr->data[A_OCR1BL];
    s.lbrake = l1 && l2;
    s.rbrake = r1 && r2;
    s.left = (l1 && !l2) ? lp : (!l1 && l2) ? -lp : 0;
    s.right = (r1 && !r2) ? rp : (!r1 && r2) ? -rp : 0;
    s.kick = !!(pd & 0x10);
    int go = !!(pd & 0x20), gc = !!(pd & 0x40);
    s.grab_pwm = avr->data[A_OCR2B];
    s.grab = (go && !gc && s.grab_pwm) ? 1 : (gc && !go && s.grab_pwm) ? -1 : 0;
    s.led = !!(pb & 0x20);
    return s;
}

#define LOGMAX 20000
typedef struct {
    avr_cycle_count_t cycle;
    pins_t p;
} change_t;
static change_t changes[LOGMAX];
static int n_changes;
static pins_t cur;

/* Wheel model */
static double wheel_pos[2];  /* ticks, fractional */
static long wheel_ticks[2];  /* emitted ticks */
static const uint8_t GRAY[4] = {0, 1, 3, 2}; /* (A<<1|B): 00 01 11 10 */
static void emit_wheel(int w)
{
    uint8_t g = GRAY[((wheel_ticks[w] % 4) + 4) % 4];
    avr_raise_irq(pc_irq[2 * w], (g >> 1) & 1);  /* A */
    avr_raise_irq(pc_irq[2 * w + 1], g & 1);     /* B */
}

static avr_cycle_count_t sample_cb(avr_t *a, avr_cycle_count_t when, void *p)
{
    (void)a;
    (void)p;
    pins_t s = read_pins();
    if (memcmp(&s, &cur, sizeof s) != 0 && n_changes < LOGMAX) {
        changes[n_changes].cycle = when;
        changes[n_changes].p = s;
        n_changes++;
    }
    cur = s;
    int v[2] = {s.left, s.right};
    for (int w = 0; w < 2; w++) {
        wheel_pos[w] += v[w] / 255.0 * TICKS_PER_S_FULL * (SAMPLE_CYCLES / (double)F_CPU);
        long t = (long)floor(wheel_pos[w]);
        while (t != wheel_ticks[w]) {
            wheel_ticks[w] += (t > wheel_ticks[w]) ? 1 : -1;
            emit_wheel(w);
        }
    }
    return when + SAMPLE_CYCLES;
}

/* ------------------------------------------------------------ running */
static avr_cycle_count_t busy_cycles;
static int crashed;
static int resets; /* chip resets seen (watchdog) */
static double moving_cycles_per_ms; /* measured in test_move_kick */
static avr_cycle_count_t sample_cb(avr_t *a, avr_cycle_count_t when, void *p);
static unsigned min_sp = 0xffff; /* lowest stack pointer seen */
static unsigned bss_end;          /* end of the statics (argv[3], from avr-nm __bss_end), 0 = unknown */
static void run_until(avr_cycle_count_t end)
{
    while (avr->cycle < end) {
        int before = avr->state;
        avr_cycle_count_t c0 = avr->cycle;
        uint32_t pc0 = avr->pc;
        int st = avr_run(avr);
        if (avr->pc == 0 && pc0 != 0) {
            /* simavr's reset drops every cycle timer: start the sampler again */
            resets++;
            avr_cycle_timer_register(avr, SAMPLE_CYCLES, sample_cb, NULL);
            if (feeding)
                avr_cycle_timer_register(avr, 1, feed_cb, NULL);
        }
        if (before == cpu_Running)
            busy_cycles += avr->cycle - c0;
        unsigned sp = avr->data[0x5d] | (avr->data[0x5e] << 8);
        if (sp < min_sp)
            min_sp = sp;
        if (st == cpu_Done || st == cpu_Crashed) {
            crashed = 1;
            printf("simavr: cpu stopped (state %d) at cycle %llu, pc 0x%04x (previous step at 0x%04x), SP 0x%04x\n", st,
                   (unsigned long long)avr->cycle, (unsigned)avr->pc, (unsigned)pc0, sp);
            return;
        }
    }
}
static void run_ms(double ms) { run_until(avr->cycle + MS(ms)); }

static int tx_find(int from, const char *s)
{
    int n = (int)strlen(s);
    for (int i = from; i + n <= tx_n; i++)
        if (memcmp(tx + i, s, n) == 0)
            return i;
    return -1;
}

static void boot(const char *elf, int answer)
{
    elf_firmware_t f;
    memset(&f, 0, sizeof f);
    if (elf_read_firmware(elf, &f)) {
        fprintf(stderr, "cannot read %s\n", elf);
        exit(2);
    }
    if (avr)
        avr_terminate(avr);
    avr = avr_make_mcu_by_name("atmega328p");
    if (!avr) {
        fprintf(stderr, "simavr has no atmega328p\n");
        exit(2);
    }
    avr_init(avr);
    avr->sleep = no_sleep;
    f.frequency = F_CPU;
    avr_load_firmware(avr, &f);
    avr->frequency = F_CPU;

    uint32_t flags = 0;
    avr_ioctl(avr, AVR_IOCTL_UART_GET_FLAGS('0'), &flags);
    flags &= ~AVR_UART_FLAG_STDIO;
    avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS('0'), &flags);
    uart_in = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT), uart_out_cb, NULL);
    for (int i = 0; i < 4; i++)
        pc_irq[i] = avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('C'), i);

    tx_n = 0;
    in_head = in_tail = feeding = 0;
    radio_answers = answer;
    radio_in_cmd = radio_done = 0;
    radio_line_n = 0;
    radio_log[0] = 0;
    n_changes = 0;
    memset(&cur, 0, sizeof cur);
    memset(wheel_pos, 0, sizeof wheel_pos);
    memset(wheel_ticks, 0, sizeof wheel_ticks);
    busy_cycles = 0;
    crashed = 0;
    resets = 0;
    avr_cycle_timer_register(avr, SAMPLE_CYCLES, sample_cb, NULL);
}

/* Boot and wait past the radio set-up; then put the encoder pins in the
 * model's state. (simavr copies a PORT write of input pins into PIN: the
 * firmware's pull-up enable at init makes PC0..PC3 read 1 until the harness
 * drives them; a real encoder drives them from the start. The firmware writes
 * PORTC only at init, so nothing overwrites the modelled encoder levels.) */
static void boot_ready(int answer, double ms)
{
    boot(elf_path, answer);
    run_ms(ms);
    for (int i = 0; i < 4; i++) { /* force a change: simavr filters repeated values */
        avr_raise_irq(pc_irq[i], 1);
        avr_raise_irq(pc_irq[i], 0);
    }
    for (int w = 0; w < 2; w++)
        emit_wheel(w);
    run_ms(1);
}

/* Time (ms since the cycle `from`) of the first pin change at or after
 * `from` for which pred() holds; -1 if none. */
typedef int (*pred_t)(const pins_t *);
static double first_change(avr_cycle_count_t from, pred_t pred, int *index)
{
    for (int i = 0; i < n_changes; i++)
        if (changes[i].cycle >= from && pred(&changes[i].p)) {
            if (index)
                *index = i;
            return (changes[i].cycle - from) / (double)MS(1);
        }
    return -1;
}
/* Like first_change, but pred() must also hold for every change in the
 * following `min_ms` (ignores states seen mid-update of several registers). */
static double first_stable(avr_cycle_count_t from, pred_t pred, int *index, double min_ms)
{
    for (int i = 0; i < n_changes; i++) {
        if (changes[i].cycle < from || !pred(&changes[i].p))
            continue;
        int ok = 1;
        for (int j = i + 1; j < n_changes && changes[j].cycle < changes[i].cycle + MS(min_ms); j++)
            if (!pred(&changes[j].p))
                ok = 0;
        if (ok) {
            if (index)
                *index = i;
            return (changes[i].cycle - from) / (double)MS(1);
        }
    }
    return -1;
}

/* The grabber/kicker phases after `from`: each entry one state that lasted
 * at least 5 ms, as 'C' (close, full power), 'c' (close, reduced power),
 * 'O' (open), 'K' (kick), '-' (all off). */
static void phases(avr_cycle_count_t from, char *out, int max, double *len_ms)
{
    int n = 0;
    for (int i = 0; i < n_changes && n < max - 1; i++) {
        if (changes[i].cycle < from)
            continue;
        avr_cycle_count_t end = i + 1 < n_changes ? changes[i + 1].cycle : avr->cycle;
        double len = (end - changes[i].cycle) / (double)MS(1);
        if (len < 5)
            continue;
        const pins_t *p = &changes[i].p;
        char c = p->kick ? 'K' : p->grab > 0 ? 'O' : p->grab < 0 ? (p->grab_pwm == 255 ? 'C' : 'c') : '-';
        if (n > 0 && out[n - 1] == c) {
            len_ms[n - 1] += len;
            continue;
        }
        len_ms[n] = len;
        out[n++] = c;
    }
    out[n] = 0;
}

static int p_motors_fwd(const pins_t *p) { return p->left > 0 && p->right > 0; }
static int p_motors_stopped(const pins_t *p) { return p->left == 0 && p->right == 0; }
static int p_motors_any(const pins_t *p) { return p->left != 0 || p->right != 0; }
static int p_kick_on(const pins_t *p) { return p->kick; }
static int p_kick_off(const pins_t *p) { return !p->kick; }
static int p_grab_any(const pins_t *p) { return p->grab != 0; }

/* ------------------------------------------------------------ tests */

static void check_no_reset(void);

/* The n-th (0-based) boot report "d<robot><base64 of 3 bytes><checksum>\r\n"
 * in what the AVR sent: checks its framing and checksum, returns its payload
 * in out[3]; 0 if there is no such valid frame. */
static int boot_report(int nth, uint8_t out[3])
{
    for (int i = 0; i + 10 <= tx_n; i++) {
        if (tx[i] != 'd' || tx[i + 1] != (uint8_t)robot || tx[i + 8] != '\r' || tx[i + 9] != '\n')
            continue;
        if (nth-- > 0)
            continue;
        char body[7], ck[3];
        memcpy(body, tx + i, 6);
        body[6] = 0;
        checksum(body, ck);
        if (tx[i + 6] != (uint8_t)ck[0] || tx[i + 7] != (uint8_t)ck[1])
            return 0;
        int v[4];
        for (int k = 0; k < 4; k++)
            if ((v[k] = b64val(body[2 + k])) < 0)
                return 0;
        out[0] = (uint8_t)(v[0] << 2 | v[1] >> 4);
        out[1] = (uint8_t)(v[1] << 4 | v[2] >> 2);
        out[2] = (uint8_t)(v[2] << 6 | v[3]);
        return 1;
    }
    return 0;
}

static void test_radio_setup(void)
{
    printf("\n# radio set-up, radio answering\n");
    boot_ready(1, 400);
    char expect[256];
    const char *ch = robot == '1' ? "60" : "67";
    snprintf(expect, sizeof expect,
             "~~~ATEE1\rATAC\rATEK00000000000000000000000000000000\rATID6810\rATCN%s\rATAC\rATWR\rATDN\r", ch);
    check(strcmp(radio_log, expect) == 0, "AT sequence byte-exact (%d bytes sent)", (int)strlen(radio_log));
    if (strcmp(radio_log, expect) != 0) {
        printf("      sent:     ");
        for (const char *c = radio_log; *c; c++)
            printf(*c == '\r' ? "\\r" : "%c", *c);
        printf("\n");
    }
    check(cur.led == 1, "LED (D13) lit: every set-up step answered");
    uint8_t rep[3] = {0};
    int have = boot_report(0, rep);
    check(have && rep[0] == 'B' && rep[2] == 0x80 && !(rep[1] & 0x08),
          "boot report to d: framed, checksum ok, 'B', reset flags %02x (no watchdog), set-up %02x (answered, 0 failed)",
          rep[1], rep[2]);
    check(cur.left == 0 && cur.right == 0 && !cur.kick && cur.grab == 0, "actuators off after boot");
    check_no_reset();
}

/* Count of the guard string in everything the AVR sent: one per boot. */
static int guards_sent(void)
{
    int n = 0;
    size_t g = strlen(guard);
    for (int i = 0; i + (int)g <= tx_n; i++)
        if (memcmp(tx + i, guard, g) == 0)
            n++;
    return n;
}
static void check_no_reset(void)
{
    int n = guards_sent();
    check(n == 1 && resets == 0, "no reset during the run (radio set-up sent %d times, %d resets)", n, resets);
}

static int p_motors_off_and_reset(const pins_t *p) { return p->left == 0 && p->right == 0; }

/* A hung firmware: the harness sends the robot on a long move, then makes
 * the CPU spin in "rjmp .-2" (written over the last flash word), interrupt
 * handlers still running. The PWM hardware keeps the motors running until the watchdog resets
 * the chip; after the reset the firmware must turn them off and boot again. */
static void test_watchdog(void)
{
    printf("\n# watchdog: a hung main loop is reset\n");
    boot_ready(1, 400);
    uint8_t prog[] = {0x02, 0xd0, 0x07}; /* move 2000 */
    char pkt[128], ck[3];
    make_packet(robot, 'c', prog, sizeof prog, pkt, ck);
    send_str(pkt);
    run_ms(200);
    check(cur.left > 0 && cur.right > 0, "moving before the hang");
    uint32_t hang = avr->flashend - 1; /* last word */
    avr->flash[hang] = 0xff;           /* rjmp .-2 = 0xcfff, little-endian */
    avr->flash[hang + 1] = 0xcf;
    avr->pc = hang; /* interrupts stay on: handlers run, the main loop is stuck */
    avr_cycle_count_t t0 = avr->cycle;
    run_ms(1000);
    double off = first_stable(t0, p_motors_off_and_reset, NULL, 1.0);
    check(off > 400 && off < 700, "motors off %.1f ms after the hang (watchdog 0.5 s nominal)", off);
    int n = guards_sent();
    check(resets == 1 && n == 2, "the chip was reset once and the firmware booted again (radio set-up sent %d times)",
          n);
    run_ms(1000); /* past the second set-up (the radio model answers only the first) */
    uint8_t rep[3] = {0};
    int have = boot_report(1, rep);
    check(have && rep[0] == 'B' && (rep[1] & 0x08), "second boot report gives the watchdog as reset cause (flags %02x)",
          rep[1]);
}

/* Back-to-back packets at full line rate: the longest program for us is
 * followed at once by two more packets; the RX ring must absorb the bytes
 * that arrive while the first one is decoded and compiled. */
static void test_back_to_back(void)
{
    printf("\n# back-to-back packets at line rate\n");
    boot_ready(1, 400);
    char other = robot == '1' ? '2' : '1';
    uint8_t p1[39], p2[39];
    for (int i = 0; i < 39; i += 3) {
        p1[i] = p2[i] = 0x00;
        p1[i + 1] = 0x01;
        p2[i + 1] = 0x02;
        p1[i + 2] = p2[i + 2] = 0x00;
    }
    char a[128], b[128], c[128], cka[3], ckb[3], ckc[3], acks[64];
    make_packet(robot, 'c', p1, sizeof p1, a, cka);
    make_packet(other, 'c', p1, sizeof p1, b, ckb);
    make_packet(robot, 'c', p2, sizeof p2, c, ckc);
    snprintf(acks, sizeof acks, "c$%s\r\nc$%s\r\n", cka, ckc);
    int mark = tx_n;
    send_str(a);
    send_str(b);
    send_str(c);
    run_ms(100);
    int ok = tx_n - mark == (int)strlen(acks) && memcmp(tx + mark, acks, strlen(acks)) == 0;
    check(ok, "58-byte packet for us, 58 for the other robot, 58 for us, no gaps: exactly our two acks (%d bytes)",
          tx_n - mark);
    /* The same while driving (drive control in every 1 ms poll). */
    uint8_t mv[] = {0x02, 0xd0, 0x07}; /* move 2000 */
    char m[128], ckm[3];
    make_packet(robot, 'c', mv, sizeof mv, m, ckm);
    send_str(m);
    run_ms(150);
    int moving = cur.left > 0 && cur.right > 0;
    mark = tx_n;
    send_str(a);
    send_str(b);
    send_str(c);
    run_ms(100);
    ok = tx_n - mark == (int)strlen(acks) && memcmp(tx + mark, acks, strlen(acks)) == 0;
    check(moving && ok, "the same three packets while moving: exactly our two acks (%d bytes)", tx_n - mark);
    check_no_reset();
}

/* Peripheral set-up after boot, read from the I/O registers (simavr passes
 * UART bytes whatever the baud, so the baud is checked here). */
static void test_registers(void)
{
    printf("\n# peripheral registers after boot\n");
    boot_ready(1, 400);
    uint8_t *d = avr->data;
    int u2x = (d[0xC0] >> 1) & 1;
    unsigned ubrr = d[0xC4] | ((d[0xC5] & 0x0f) << 8);
    double baud = (double)F_CPU / ((u2x ? 8 : 16) * (ubrr + 1.0));
    double err = (baud / 115200.0 - 1) * 100;
    check(fabs(err) < 2.5, "USART0 %.0f baud (U2X %d, UBRR %u): %+.1f %% from 115200", baud, u2x, ubrr, err);
    check((d[0xC2] & 0x3e) == 0x06 && (d[0xC1] & 0x04) == 0, "USART0 8N1 (UCSR0C %02x)", d[0xC2]);
    check((d[0xC1] & 0x98) == 0x98, "USART0 RX, TX and RX interrupt enabled (UCSR0B %02x)", d[0xC1]);
    /* Timer0 CTC, clk/64, OCR0A 249, compare A interrupt: 1 kHz */
    check((d[0x44] & 3) == 2 && (d[0x45] & 0x0f) == 3 && d[0x47] == 249 && (d[0x6E] & 2),
          "Timer0: CTC, clk/64, OCR0A 249, OCIE0A (1 ms tick)");
    /* Timer1: COM1A1 COM1B1, WGM 0001 phase-correct 8-bit, clk/1 */
    check(d[0x80] == 0xA1 && (d[0x81] & 0x1f) == 0x01, "Timer1: OC1A/OC1B non-inverting phase-correct 8-bit PWM, clk/1 "
          "(TCCR1A %02x TCCR1B %02x)", d[0x80], d[0x81]);
    check((d[0xB0] & 0x33) == 0x21 && (d[0xB1] & 0x0f) == 0x01, "Timer2: OC2B non-inverting phase-correct PWM, clk/1 "
          "(TCCR2A %02x TCCR2B %02x)", d[0xB0], d[0xB1]);
    check((d[0x24] & 0x3f) == 0x3f, "DDRB: PB0..PB5 outputs (%02x)", d[0x24]);
    check((d[0x2A] & 0xfc) == 0xfc && (d[0x2A] & 0x01) == 0, "DDRD: PD2..PD7 outputs, PD0 input (%02x)", d[0x2A]);
    check((d[0x27] & 0x0f) == 0 && (d[0x6B + 1] & 0x0f) == 0x0f && (d[0x68] & 0x02),
          "encoders: PC0..PC3 inputs, PCINT8..11 enabled, PCIE1 (DDRC %02x PCMSK1 %02x PCICR %02x)", d[0x27], d[0x6C],
          d[0x68]);
    check((d[0x60] & 0x2f) == 0x0d, "watchdog: reset mode, 0.5 s (WDTCSR %02x)", d[0x60]);
    check(d[0x25] & 0x01, "radio enable (D8) high");
    check_no_reset();
}

static void test_radio_silent(void)
{
    printf("\n# radio set-up, no radio answering\n");
    boot(elf_path, 0);
    run_ms(1000);
    check(strcmp(radio_log, "~~~") == 0 && tx_n == 3, "only the guard was sent before its timeout (sent %d bytes)",
          tx_n);
    run_ms(300); /* past STARTUP 100 + GUARD_TIMEOUT 1000 */
    check(cur.led == 0, "LED (D13) off: set-up not answered");
    uint8_t rep[3] = {0};
    int have = boot_report(0, rep);
    check(have && rep[0] == 'B' && rep[2] == 0x00, "boot report to d: set-up %02x (guard not answered)", rep[2]);
    /* The firmware must now run: a packet gets acked. */
    uint8_t prog[] = {0x00, 0x0a, 0x00}; /* wait 10 */
    char pkt[128], ck[3], ack[16];
    make_packet(robot, 'c', prog, sizeof prog, pkt, ck);
    int mark = tx_n;
    send_str(pkt);
    run_ms(50);
    snprintf(ack, sizeof ack, "c$%s\r\n", ck);
    check(tx_find(mark, ack) == mark, "after the set-up timed out, a packet is acked (%.*s)", (int)strlen(pkt) - 2,
          pkt);
    check_no_reset();
}

static void test_move_kick(void)
{
    printf("\n# move 300; kick 200 for robot %c\n", robot);
    boot_ready(1, 400);
    uint8_t prog[] = {0x02, 0x2c, 0x01, 0x04, 0xc8, 0x00}; /* move 300; kick 200 */
    char pkt[128], ck[3], ack[16];
    make_packet(robot, 'c', prog, sizeof prog, pkt, ck);
    snprintf(ack, sizeof ack, "c$%s\r\n", ck);
    int mark = tx_n;
    avr_cycle_count_t t0 = avr->cycle;
    send_str(pkt);
    run_ms(100);
    avr_cycle_count_t b0 = busy_cycles;
    run_ms(300); /* mid-move: drive control in every poll, encoder interrupts */
    moving_cycles_per_ms = (busy_cycles - b0) / 300.0;
    run_ms(4600);
    int pos = tx_find(mark, ack);
    check(pos == mark && tx_n == mark + (int)strlen(ack), "ack byte-exact and alone: %.*s (packet %.*s)",
          (int)strlen(ack) - 2, ack, (int)strlen(pkt) - 2, pkt);
    double pkt_ms = (last_in_cycle - t0) / (double)MS(1);
    if (pos >= 0) {
        double ack_ms = (tx_cycle[pos] - last_in_cycle) / (double)MS(1);
        check(ack_ms >= 0 && ack_ms < 2.0, "ack starts %.3f ms after the packet's last byte", ack_ms);
    }
    int i_on, i_off;
    double on = first_change(t0, p_motors_fwd, &i_on);
    check(on >= 0, "both motors driven forward %.1f ms after the packet's first byte (packet %.1f ms long)", on,
          pkt_ms);
    double off = -1;
    if (on >= 0) {
        printf("      PWM at start: left %d right %d\n", changes[i_on].p.left, changes[i_on].p.right);
        double d = first_stable(changes[i_on].cycle, p_motors_stopped, &i_off, 1.0);
        off = d >= 0 ? (changes[i_off].cycle - t0) / (double)MS(1) : -1; /* exact, from cycles */
    }
    double mm_l = wheel_ticks[0] * UM_PER_TICK / 1000.0, mm_r = wheel_ticks[1] * UM_PER_TICK / 1000.0;
    check(off >= 0, "motors stopped again at %.1f ms, after %.1f ms of motion", off, off - on);
    check(fabs(mm_l - 300) < 15 && fabs(mm_r - 300) < 15,
          "modelled wheels travelled %.1f mm / %.1f mm (encoder counts %ld / %ld), target 300 +- 15", mm_l, mm_r,
          wheel_ticks[0], wheel_ticks[1]);
    int i_k, i_k2;
    double k_on = first_change(t0, p_kick_on, &i_k);
    double k_len = k_on >= 0 ? first_change(changes[i_k].cycle, p_kick_off, &i_k2) : -1;
    check(k_on >= 0 && k_len >= 0, "kicker pulsed");
    if (k_on >= 0 && k_len >= 0) {
        check(fabs(k_len - 200) <= 3, "kick pulse %.1f ms long (programmed 200 +- 3)", k_len);
        check(off >= 0 && k_on >= off, "kick starts at %.1f ms, after the move ended (%.1f ms)", k_on, off);
        int pulses = 0;
        for (int i = 1; i < n_changes; i++)
            if (changes[i].cycle >= t0 && changes[i].p.kick && !changes[i - 1].p.kick)
                pulses++;
        check(pulses == 1, "exactly one kick pulse (%d)", pulses);
    }
    double g = first_change(t0, p_grab_any, NULL);
    check(g >= 0 && off >= 0 && g >= off, "grabber motor used after the move (first at %.1f ms)", g);
    if (off >= 0) {
        char ph[32];
        double len[32];
        phases(t0 + MS(off), ph, sizeof ph, len);
        /* REFERENCE.md: force-close the grabbers, open them partly, kick, open fully. */
        check(strcmp(ph, "COKO-") == 0, "kick sequence close, open, kick, open, off: %s", ph);
        for (int i = 0; ph[i]; i++)
            if (ph[i] != '-')
                printf("      phase %c %.1f ms\n", ph[i], len[i]);
    }
    check(!cur.kick && cur.left == 0 && cur.right == 0 && cur.grab == 0, "everything off at the end");
    printf("      timeline, ms after the packet's first byte (motor-only changes thinned to every 25th):\n");
    int motor_rows = 0;
    for (int i = 0; i < n_changes; i++) {
        if (changes[i].cycle < t0)
            continue;
        const pins_t *a = &changes[i].p, *b = i > 0 ? &changes[i - 1].p : NULL;
        int motor_only = b && a->kick == b->kick && a->grab == b->grab && a->grab_pwm == b->grab_pwm &&
                         a->left != 0 && a->right != 0;
        if (motor_only && (motor_rows++ % 25) != 0)
            continue;
        printf("      %8.1f  L %4d R %4d%s  kick %d  grab %2d (pwm %3d)\n", (changes[i].cycle - t0) / (double)MS(1),
               a->left, a->right, a->lbrake ? " brake" : "", a->kick, a->grab, a->grab_pwm);
    }
    check_no_reset();
}

static int p_spin_cw(const pins_t *p) { return p->left > 0 && p->right < 0; }

static void test_spin_close(void)
{
    printf("\n# spin 900 (15 degrees clockwise), then close grabbers\n");
    boot_ready(1, 400);
    uint8_t prog[] = {0x03, 0x84, 0x03, 0x07}; /* spin 900; close */
    char pkt[128], ck[3], ack[16];
    make_packet(robot, 'c', prog, sizeof prog, pkt, ck);
    snprintf(ack, sizeof ack, "c$%s\r\n", ck);
    int mark = tx_n;
    avr_cycle_count_t t0 = avr->cycle;
    send_str(pkt);
    run_ms(3000);
    check(tx_find(mark, ack) == mark, "acked (%.*s)", (int)strlen(pkt) - 2, pkt);
    int i_on;
    double on = first_change(t0, p_spin_cw, &i_on);
    check(on >= 0, "left wheel forward, right wheel backward at %.1f ms", on);
    double off = on >= 0 ? first_stable(changes[i_on].cycle, p_motors_stopped, NULL, 1.0) : -1;
    check(off >= 0, "spin ended %.1f ms later", off);
    /* 15 degrees about the centre, wheel base 155 mm: 77.5 * pi / 12 = 20.3 mm per wheel */
    double mm_l = wheel_ticks[0] * UM_PER_TICK / 1000.0, mm_r = wheel_ticks[1] * UM_PER_TICK / 1000.0;
    check(fabs(mm_l - 20.3) < 5 && fabs(mm_r + 20.3) < 5, "wheels travelled %.1f / %.1f mm (expected +-20.3 +- 5)",
          mm_l, mm_r);
    if (off >= 0) {
        char ph[32];
        double len[32];
        phases(changes[i_on].cycle + MS(off), ph, sizeof ph, len);
        /* REFERENCE.md: slow close, (slow) open, fast close, slow close. */
        check(strcmp(ph, "cOCc-") == 0, "close sequence close slowly, open, close fast, close slowly, off: %s", ph);
    }
    check_no_reset();
}

/* Extra busy CPU cycles that one packet costs: busy cycles over a window of
 * WINDOW ms that holds the packet, minus those of an idle window of the same
 * length just before (timer interrupt and poll every ms). The programs used
 * here are waits, so the robot does nothing new afterwards. */
#define WINDOW 50
static double packet_cycles(char to, const uint8_t *prog, int n, int expect_ack, int *pkt_len)
{
    char pkt[128], ck[3], ack[16];
    make_packet(to, 'c', prog, n, pkt, ck);
    snprintf(ack, sizeof ack, "c$%s\r\n", ck);
    run_ms(100);
    avr_cycle_count_t b0 = busy_cycles;
    run_ms(WINDOW);
    double idle = (double)(busy_cycles - b0);
    b0 = busy_cycles;
    int mark = tx_n;
    send_str(pkt);
    run_ms(WINDOW);
    double with = (double)(busy_cycles - b0);
    int acked = tx_find(mark, ack) == mark;
    check(acked == expect_ack && (expect_ack || tx_n == mark), "%s: %s", pkt[0] == robot ? "ours" : "other robot's",
          expect_ack ? "acked" : "not acked");
    *pkt_len = (int)strlen(pkt);
    return with - idle;
}

static void test_cycles(void)
{
    printf("\n# CPU cycles per received packet\n");
    boot_ready(1, 400);
    avr_cycle_count_t b0 = busy_cycles;
    run_ms(1000);
    printf("MEASURE idle: %.0f busy cycles per ms (of 16000: %.2f %%)\n", (busy_cycles - b0) / 1000.0,
           (busy_cycles - b0) / 1000.0 / 160.0);
    printf("MEASURE moving (100 to 400 ms into move 300): %.0f busy cycles per ms (%.2f %%)\n", moving_cycles_per_ms,
           moving_cycles_per_ms / 160.0);
    char other = robot == '1' ? '2' : '1';
    uint8_t w1[] = {0x00, 0x01, 0x00};
    uint8_t wmax[39];
    for (int i = 0; i < 39; i += 3) {
        wmax[i] = 0x00;
        wmax[i + 1] = 0x01;
        wmax[i + 2] = 0x00;
    }
    struct {
        char to;
        const uint8_t *p;
        int n;
        const char *what;
    } cases[] = {
        {robot, w1, 3, "wait 1 (3-byte program)"},
        {robot, wmax, 39, "13 x wait 1 (39-byte program)"},
        {other, w1, 3, "wait 1 for the other robot"},
        {other, wmax, 39, "13 x wait 1 for the other robot"},
    };
    for (unsigned i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        int len = 0;
        double c = packet_cycles(cases[i].to, cases[i].p, cases[i].n, cases[i].to == robot, &len);
        printf("MEASURE packet %-34s %2d bytes on the wire: %6.0f cycles (%4.0f per byte, %.2f ms of CPU)\n",
               cases[i].what, len, c, c / len, c / 16000.0);
    }
    check_no_reset();
}

static void test_not_for_us(void)
{
    printf("\n# packets to ignore\n");
    boot_ready(1, 400);
    uint8_t prog[] = {0x02, 0x2c, 0x01};
    char pkt[128], ck[3];
    char other = robot == '1' ? '2' : '1';
    make_packet(other, 'c', prog, sizeof prog, pkt, ck);
    int mark = tx_n;
    avr_cycle_count_t t0 = avr->cycle;
    send_str(pkt);
    run_ms(200);
    check(tx_n == mark, "packet for robot %c: no ack (%d bytes sent)", other, tx_n - mark);
    check(first_change(t0, p_motors_any, NULL) < 0, "packet for robot %c: motors untouched", other);
    make_packet(robot, 'c', prog, sizeof prog, pkt, ck);
    char *ckp = pkt + strlen(pkt) - 4;
    *ckp = (*ckp == 'A') ? 'B' : 'A'; /* corrupt the checksum */
    mark = tx_n;
    t0 = avr->cycle;
    send_str(pkt);
    run_ms(200);
    check(tx_n == mark, "bad checksum: no ack");
    check(first_change(t0, p_motors_any, NULL) < 0, "bad checksum: motors untouched");
    check_no_reset();
}

static void test_replace(void)
{
    printf("\n# a new program replaces a move\n");
    boot_ready(1, 400);
    uint8_t prog[] = {0x02, 0xd0, 0x07}; /* move 2000 */
    char pkt[128], ck[3], ack[16];
    make_packet(robot, 'c', prog, sizeof prog, pkt, ck);
    avr_cycle_count_t t0 = avr->cycle;
    send_str(pkt);
    run_ms(300);
    check(cur.left > 0 && cur.right > 0, "moving 300 ms into move 2000");
    /* empty program: cancels everything interruptible */
    make_packet(robot, 'c', NULL, 0, pkt, ck);
    snprintf(ack, sizeof ack, "c$%s\r\n", ck);
    int mark = tx_n;
    avr_cycle_count_t t1 = avr->cycle;
    send_str(pkt);
    run_ms(100);
    check(tx_find(mark, ack) == mark, "empty program acked (%.*s)", (int)strlen(pkt) - 2, pkt);
    double stop = first_stable(t1, p_motors_stopped, NULL, 1.0);
    check(stop >= 0 && stop < 5, "motors stopped %.2f ms after the empty program started", stop);
    double mm = wheel_ticks[0] * UM_PER_TICK / 1000.0;
    check(mm > 100 && mm < 500, "travelled %.0f mm of 2000 before the stop", mm);
    (void)t0;
    check_no_reset();
}

static int kick_pulses(avr_cycle_count_t from)
{
    int pulses = 0;
    for (int i = 1; i < n_changes; i++)
        if (changes[i].cycle >= from && changes[i].p.kick && !changes[i - 1].p.kick)
            pulses++;
    return pulses;
}

static void test_dedupe(void)
{
    printf("\n# sequence numbers: a resent program is acked again but not run again\n");
    boot_ready(1, 400);
    uint8_t prog[] = {0x0e, 0x07, 0x00, 0x04, 0x64, 0x00}; /* seq 7; kick 100 */
    char pkt[128], ck[3], ack[16];
    make_packet(robot, 'c', prog, sizeof prog, pkt, ck);
    snprintf(ack, sizeof ack, "c$%s\r\n", ck);
    avr_cycle_count_t t0 = avr->cycle;
    int mark = tx_n;
    send_str(pkt);
    run_ms(1500);
    check(tx_find(mark, ack) == mark, "first copy acked (%.*s)", (int)strlen(pkt) - 2, pkt);
    check(kick_pulses(t0) == 1, "first copy kicked");
    mark = tx_n;
    avr_cycle_count_t t1 = avr->cycle;
    send_str(pkt);
    run_ms(1500);
    check(tx_find(mark, ack) == mark, "resent copy acked too");
    check(kick_pulses(t1) == 0, "resent copy did not kick again (%d pulses)", kick_pulses(t1));
    prog[1] = 0x08; /* seq 8: a new program */
    make_packet(robot, 'c', prog, sizeof prog, pkt, ck);
    avr_cycle_count_t t2 = avr->cycle;
    send_str(pkt);
    run_ms(1500);
    check(kick_pulses(t2) == 1, "seq 8 kicked");
    check_no_reset();
}

/* The spec counts a packet's bytes up to and including the newline (at most
 * 60), and the receiver allows a bare '\n': 59 characters then carry a
 * 41-byte program, one more than with "\r\n". It must run, not be refused
 * with error 04. */
static void test_bare_newline(void)
{
    printf("\n# 60 bytes ended by a bare LF: a 41-byte program runs\n");
    boot_ready(1, 400);
    uint8_t prog[41];
    int n = 0;
    for (int i = 0; i < 12; i++) { /* wait 1 */
        prog[n++] = 0x00;
        prog[n++] = 0x01;
        prog[n++] = 0x00;
    }
    prog[n++] = 0x09; /* speed 200 */
    prog[n++] = 200;
    prog[n++] = 0x04; /* kick 100 */
    prog[n++] = 0x64;
    prog[n++] = 0x00;
    char pkt[128], ck[3], ack[16];
    make_packet(robot, 'c', prog, n, pkt, ck);
    int len = (int)strlen(pkt);
    pkt[len - 2] = '\n'; /* drop the CR */
    pkt[len - 1] = 0;
    snprintf(ack, sizeof ack, "c$%s\r\n", ck);
    avr_cycle_count_t t0 = avr->cycle;
    int mark = tx_n;
    send_str(pkt);
    run_ms(1500);
    check(n == 41 && (int)strlen(pkt) == 60, "packet: %d-byte program, %d bytes on the wire", n, (int)strlen(pkt));
    check(tx_find(mark, ack) == mark, "acked (c$%s)", ck);
    char err_start[4] = {'\n', 'e', robot, 0};
    check(tx_find(mark, err_start) < 0, "no error frame to e (%d bytes sent)", tx_n - mark);
    check(kick_pulses(t0) == 1, "the program ran to its kick (%d pulses)", kick_pulses(t0));
    check_no_reset();
}

int main(int argc, char **argv)
{
    if (argc < 2) {
        fprintf(stderr, "usage: %s firmware.elf [robot id]\n", argv[0]);
        return 2;
    }
    elf_path = argv[1];
    if (argc > 2)
        robot = argv[2][0];
    if (argc > 3)
        bss_end = (unsigned)strtoul(argv[3], NULL, 16) & 0xffff;
    char ck[3];
    checksum("dt6bas2", ck);
    check(strcmp(ck, "La") == 0, "harness checksum(\"dt6bas2\") == \"La\" (got %s)", ck);

    test_radio_setup();
    test_radio_silent();
    test_move_kick();
    test_not_for_us();
    test_replace();
    test_spin_close();
    test_dedupe();
    test_bare_newline();
    test_back_to_back();
    test_registers();
    test_watchdog();
    test_cycles();
    if (crashed)
        check(0, "simulated CPU stopped or crashed");
    printf("MEASURE deepest stack: SP 0x%04x, %u bytes below RAMEND 0x08ff\n", min_sp, 0x8ff - min_sp);
    if (bss_end) {
        printf("MEASURE free SRAM between the statics (end 0x%04x) and the deepest stack: %d bytes\n", bss_end,
               (int)min_sp - (int)bss_end);
        check((int)min_sp - (int)bss_end >= 128, "at least 128 bytes of SRAM never touched by the stack");
    }
    printf("\n%d passed, %d failed\n", passed, failed);
    return failed ? 1 : 0;
}
