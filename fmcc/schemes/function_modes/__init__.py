"""The function-mode scheme: Tsuji, Ohnishi and Šabanović, IEEE TIE 2007 (eqs. 1–28)."""
