"""Motor and sensor drivers, emulators, the control loop and logging."""
