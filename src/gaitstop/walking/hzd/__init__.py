"""HZD walking: virtual constraints, their controller, the zero dynamics and periodic gaits."""
