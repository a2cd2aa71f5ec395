"""The standing controllers: K_B, K_G, K_D and their supervisor (thesis §5), the MPC."""
