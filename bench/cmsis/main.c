/* Side by side in QEMU's netduinoplus2 (Cortex-M4F): ARM's CMSIS-NN int8 fully connected
 * kernels and CMSIS-DSP's f32 matrix-vector product on the layer shapes of mow's Humanoid
 * policy (actor 348-64-64-17, critic 348-64-1), instructions counted as mow's firmware counts
 * them: SysTick on the 168 MHz core clock under `qemu -icount shift=4` (one instruction is
 * 2.688 counts). Prints one line per kernel and shape. bench/cmsis/run.sh builds and runs it. */
#include <stdint.h>
#include <string.h>
#include "arm_nnfunctions.h"
#include "dsp/matrix_functions.h"

#define SYST_CSR (*(volatile uint32_t *)0xE000E010)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018)
#define CPACR (*(volatile uint32_t *)0xE000ED88)

static int semihost(int op, const void *arg) {
    register int r0 __asm__("r0") = op;
    register const void *r1 __asm__("r1") = arg;
    __asm__ volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}
static void put(const char *s) { semihost(0x04, s); }
static void put_u(uint32_t v) {
    char b[12];
    int i = 11;
    b[i] = 0;
    do { b[--i] = (char)('0' + v % 10); v /= 10; } while (v);
    put(&b[i]);
}

static uint32_t lcg = 12345;
static uint32_t next(void) { lcg = lcg * 1664525u + 1013904223u; return lcg >> 8; }

#define MAXW (348 * 64)
static int8_t w8[MAXW];
static float wf[MAXW];
static int8_t x8[348];
static float xf[348];
static int32_t bias[64];
static int32_t mult[64];
static int32_t shift[64];
static int8_t y8[64];
static float yf[64];

static inline uint32_t now(void) { return SYST_CVR; }
/* Instructions between two SysTick readings (down counter), minus the readings' own cost. */
static uint32_t instructions(uint32_t c0, uint32_t c1, uint32_t base) {
    uint32_t counts = (c0 - c1) & 0x00ffffff;
    uint32_t n = (counts * 1000u + 1344u) / 2688u;
    return n > base ? n - base : 0;
}

static uint32_t fc_s8(int in, int out, int per_channel) {
    cmsis_nn_context ctx = {0, 0};
    cmsis_nn_fc_params fc = {0};
    fc.input_offset = 0;
    fc.filter_offset = 0;
    fc.output_offset = 0;
    fc.activation.min = 0; /* ReLU, as mow's hidden layers */
    fc.activation.max = 127;
    cmsis_nn_dims in_d = {1, 1, 1, in}, f_d = {in, 1, 1, out}, b_d = {1, 1, 1, out}, o_d = {1, 1, 1, out};
    uint32_t c0, c1;
    if (per_channel) {
        cmsis_nn_per_channel_quant_params q = {mult, shift};
        c0 = now();
        arm_fully_connected_per_channel_s8(&ctx, &fc, &q, &in_d, x8, &f_d, w8, &b_d, bias, &o_d, y8);
        c1 = now();
    } else {
        cmsis_nn_per_tensor_quant_params q = {mult[0], shift[0]};
        c0 = now();
        arm_fully_connected_s8(&ctx, &fc, &q, &in_d, x8, &f_d, w8, &b_d, bias, &o_d, y8);
        c1 = now();
    }
    return instructions(c0, c1, 0);
}

static uint32_t mv_f32(int in, int out) {
    arm_matrix_instance_f32 m = {(uint16_t)out, (uint16_t)in, wf};
    uint32_t c0 = now();
    arm_mat_vec_mult_f32(&m, xf, yf);
    uint32_t c1 = now();
    return instructions(c0, c1, 0);
}

static void line(const char *kernel, int in, int out, uint32_t n) {
    put(kernel); put(" "); put_u((uint32_t)in); put("x"); put_u((uint32_t)out);
    put(" macs "); put_u((uint32_t)(in * out)); put(" instructions "); put_u(n); put("\n");
}

int main(void) {
    for (int i = 0; i < MAXW; i++) { w8[i] = (int8_t)((int)(next() % 255) - 127); wf[i] = (float)((int)(next() % 2001) - 1000) * 1e-3f; }
    for (int i = 0; i < 348; i++) { x8[i] = (int8_t)((int)(next() % 255) - 127); xf[i] = (float)((int)(next() % 2001) - 1000) * 1e-3f; }
    for (int i = 0; i < 64; i++) { bias[i] = (int32_t)(next() % 20001) - 10000; mult[i] = 1 << 30; shift[i] = -9; }
    /* The cost of the two counter readings alone. */
    uint32_t c0 = now(), c1 = now();
    put("readings "); put_u(instructions(c0, c1, 0)); put("\n");
    static const int shapes[5][2] = {{348, 64}, {64, 64}, {64, 17}, {348, 64}, {64, 1}};
    for (int s = 0; s < 5; s++) {
        int in = shapes[s][0], out = shapes[s][1];
        line("cmsis-nn arm_fully_connected_s8", in, out, fc_s8(in, out, 0));
        line("cmsis-nn arm_fully_connected_per_channel_s8", in, out, fc_s8(in, out, 1));
        line("cmsis-dsp arm_mat_vec_mult_f32", in, out, mv_f32(in, out));
    }
    return 0;
}

extern uint32_t _sidata, _sdata, _edata, _sbss, _ebss, _stack_top;
void reset(void) {
    uint32_t *s = &_sidata, *d = &_sdata;
    while (d < &_edata) *d++ = *s++;
    for (d = &_sbss; d < &_ebss; d++) *d = 0;
    CPACR |= 0xf << 20; /* the FPU */
    __asm__ volatile("dsb\n isb");
    SYST_RVR = 0x00ffffff;
    SYST_CVR = 0;
    SYST_CSR = 5; /* core clock, enabled, no interrupt */
    main();
    static const uint32_t stop[2] = {0x20026, 0};
    semihost(0x20, stop); /* SYS_EXIT_EXTENDED: application exit */
    for (;;) {}
}

__attribute__((section(".vectors"), used)) static const void *vectors[2] = {&_stack_top, (void *)reset};
