"""Integrators, the compiled engine, the closed loop and the Result schema."""
