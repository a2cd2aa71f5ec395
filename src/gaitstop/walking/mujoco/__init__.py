"""The walker on MuJoCo: both feet free on a friction plane, the gaits walked without the pin."""
