"""Verification: back-to-back vectors against the NumPy reference (vectors.py), the uncertain plant (uncertainty.py) and fmcc verify's campaigns (campaign.py)."""
