/* The emulated board's start: the Cortex-M7 vector table at 0x0 and the reset handler, which grants
 * the FPU (CPACR CP10, CP11) before any floating-point instruction and then enters newlib's
 * semihosted C runtime (rdimon's _start: .bss zeroed, the host's argv, main, exit). Nothing here is
 * the core's: csrc/ knows no board. */
#include <stdint.h>

void lrt_target_reset(void);
void lrt_target_fault(void);
void lrt_target_systick(void);
extern void _start(void);
extern uint32_t __stack_top;

#define CPACR (*(volatile uint32_t *)0xE000ED88u)

void lrt_target_reset(void)
{
    CPACR |= 0xFu << 20;                 /* CP10 and CP11: full access */
    __asm volatile("dsb\n\tisb" ::: "memory");
    _start();
    for (;;) {
    }
}

/* Any fault: stop here (QEMU's -d int, or a timeout on the host, shows it). */
void lrt_target_fault(void)
{
    for (;;) {
    }
}

/* SysTick's interrupt: nothing unless the image defines its own (core_check.c's flight loop counts
 * its ticks there). */
__attribute__((weak)) void lrt_target_systick(void)
{
}

__attribute__((section(".vectors"), used)) static const uintptr_t vectors[16] = {
    (uintptr_t)&__stack_top,
    (uintptr_t)lrt_target_reset,
    (uintptr_t)lrt_target_fault,   /* NMI */
    (uintptr_t)lrt_target_fault,   /* HardFault */
    (uintptr_t)lrt_target_fault,   /* MemManage */
    (uintptr_t)lrt_target_fault,   /* BusFault */
    (uintptr_t)lrt_target_fault,   /* UsageFault */
    0u, 0u, 0u, 0u,
    (uintptr_t)lrt_target_fault,   /* SVCall */
    (uintptr_t)lrt_target_fault,   /* DebugMonitor */
    0u,
    (uintptr_t)lrt_target_fault,   /* PendSV */
    (uintptr_t)lrt_target_systick, /* SysTick */
};
