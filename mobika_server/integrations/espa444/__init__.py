"""ESPA 4.4.4 to a paging / nurse-call system over serial: codec, driver and a pty emulator of the paging system."""
