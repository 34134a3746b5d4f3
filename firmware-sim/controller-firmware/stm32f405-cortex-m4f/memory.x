/* STM32F405RG (the netduinoplus2's chip): 1 MiB of flash, 128 KiB of SRAM (SRAM1 112 KiB +
   SRAM2 16 KiB, contiguous at 0x20000000; the 64 KiB CCM RAM is not used). Reference manual
   RM0090, memory map. The stack grows down from the top of RAM. */
MEMORY
{
  FLASH : ORIGIN = 0x08000000, LENGTH = 1024K
  RAM   : ORIGIN = 0x20000000, LENGTH = 128K
}
