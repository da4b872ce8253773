/* QEMU mps2-an500 (ARM AN500, Cortex-M7): ZBT SSRAM1 at 0x0 holds code, the vector table and
   read-only data (the "FLASH" of cortex-m-rt); ZBT SSRAM2/3 at 0x2000_0000 is data RAM. */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   : ORIGIN = 0x20000000, LENGTH = 4M
}
