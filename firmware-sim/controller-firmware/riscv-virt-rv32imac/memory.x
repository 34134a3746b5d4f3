/* An RV32IMAC microcontroller's memory map on QEMU's `virt` board (started with -bios none, so
   the core resets to 0x80000000): 4 MiB of program flash (code and the blob, read only by
   convention: the firmware never writes it) and 64 KiB of RAM above it. virt backs both with
   its DRAM; the linker holds the firmware to these sizes. (`sifive-fe310` runs the same program in the FE310's
   16 KiB.) The stack grows down from the top of RAM. */
MEMORY
{
  FLASH : ORIGIN = 0x80000000, LENGTH = 4M
  RAM   : ORIGIN = 0x80400000, LENGTH = 64K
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
