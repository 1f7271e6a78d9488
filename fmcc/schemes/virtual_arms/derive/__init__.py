"""Derive: IR → CasADi functions of the virtual arms, the potential and the arm's dynamics."""
