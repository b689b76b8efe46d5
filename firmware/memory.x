/* Arm MPS2+ AN386 (Cortex-M4F) as emulated by QEMU `-M mps2-an386`:
   4 MiB of ZBT SSRAM for code at 0, 4 MiB for data at 0x20000000. */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   : ORIGIN = 0x20000000, LENGTH = 4M
}
