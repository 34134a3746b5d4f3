/* STM32F405RG (the netduinoplus2's chip): 1 MiB of flash, 128 KiB of SRAM (SRAM1 112 KiB +
   SRAM2 16 KiB, contiguous at 0x20000000; the 64 KiB CCM RAM is not used). Reference manual
   RM0090, memory map. The stack grows down from the top of RAM. */
MEMORY
{
  FLASH : ORIGIN = 0x08000000, LENGTH = 1024K
  RAM   : ORIGIN = 0x20000000, LENGTH = 128K
}
/* What is left of the RAM after .data and .bss is the stack. A build whose loop leaves less than
   the 4 KiB that boot and ticks need (at most 3.5 KiB measured, Humanoid's sizes) is refused
   here, before the stack could run into the loop at run time (`firmware-sim run --target`
   reports it, exit 2). */
ASSERT(_stack_start - __sheap >= 4K, "mow: less than 4 KiB of RAM is left for the stack")
