/*
 * Where the cycles of one received packet go: feeds one 58-byte packet
 * (13 x "wait 1") for robot TO after boot, and prints a histogram of busy
 * cycles per program address over the next 20 ms ("cycles address" lines).
 * harness/profile.sh maps the addresses to functions.
 * Usage: profile FIRMWARE.elf TO
 */
#define main harness_main
#include "harness.c"
#undef main

static unsigned long hist[16384];

int main(int argc, char **argv)
{
    if (argc < 3) {
        fprintf(stderr, "usage: %s firmware.elf target-robot\n", argv[0]);
        return 2;
    }
    elf_path = argv[1];
    boot_ready(1, 400);
    uint8_t prog[39];
    for (int i = 0; i < 39; i += 3) {
        prog[i] = 0x00;
        prog[i + 1] = 0x01;
        prog[i + 2] = 0x00;
    }
    char pkt[128], ck[3];
    make_packet(argv[2][0], 'c', prog, sizeof prog, pkt, ck);
    send_str(pkt);
    avr_cycle_count_t end = avr->cycle + MS(20);
    while (avr->cycle < end) {
        int running = avr->state == cpu_Running;
        avr_cycle_count_t c0 = avr->cycle;
        uint32_t pc = avr->pc;
        avr_run(avr);
        if (running && pc / 2 < 16384)
            hist[pc / 2] += avr->cycle - c0;
    }
    for (int i = 0; i < 16384; i++)
        if (hist[i])
            printf("%lu %x\n", hist[i], i * 2);
    return 0;
}
