"""Hardware supervisor: actuator-space mapping, limit checks and CAN streaming."""
