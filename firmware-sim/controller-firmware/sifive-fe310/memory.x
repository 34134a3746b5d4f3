/* The SiFive FE310-G002 of the HiFive1 Rev B, as QEMU's `sifive_e` board (with revb=true)
   emulates it: the program runs in place from the 4 MiB SPI flash, mapped at 0x20000000, from
   0x20010000 (the mask ROM jumps there; the first 64 KiB hold the board's boot loader), and
   the data RAM is the 16 KiB DTIM at 0x80000000 (FE310-G002 manual, memory map). Everything
   the firmware writes lives in those 16 KiB: the loop booted in place, the sensor frame and
   the stack, which grows down from the top. */
MEMORY
{
  FLASH : ORIGIN = 0x20010000, LENGTH = 4M - 64K
  RAM   : ORIGIN = 0x80000000, LENGTH = 16K
}
REGION_ALIAS("REGION_TEXT", FLASH);
REGION_ALIAS("REGION_RODATA", FLASH);
REGION_ALIAS("REGION_DATA", RAM);
REGION_ALIAS("REGION_BSS", RAM);
REGION_ALIAS("REGION_HEAP", RAM);
REGION_ALIAS("REGION_STACK", RAM);
/* All of the RAM above .bss is stack: no heap. */
_heap_size = 0;
/* What is left of the RAM after .data and .bss is the stack. A build whose loop leaves less than
   the 4 KiB that boot and ticks need (at most 3.5 KiB measured, Humanoid's sizes) is refused
   here, before the stack could run into the loop at run time (`firmware-sim run --target`
   reports it, exit 2). */
ASSERT(_stack_start - __estack >= 4K, "mow: less than 4 KiB of RAM is left for the stack")
