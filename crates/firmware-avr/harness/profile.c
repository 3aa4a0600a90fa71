/*
 * Where the cycles go. With TO = 1 or 2: feeds one 58-byte packet
 * (13 x "wait 1") for robot TO after boot and profiles the next 20 ms; with
 * TO = move: sends "move 2000" to robot 2 and profiles 100 to 200 ms into
 * the move. Prints a histogram of busy cycles per program address
 * ("cycles address" lines); harness/profile.sh maps them to functions.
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
    double window = 20;
    if (strcmp(argv[2], "move") == 0) {
        uint8_t mv[] = {0x02, 0xd0, 0x07};
        make_packet('2', 'c', mv, sizeof mv, pkt, ck);
        send_str(pkt);
        run_ms(100);
        window = 100;
    } else {
        make_packet(argv[2][0], 'c', prog, sizeof prog, pkt, ck);
        send_str(pkt);
    }
    avr_cycle_count_t end = avr->cycle + MS(window);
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
