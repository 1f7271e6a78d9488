"""The virtual-arm scheme: Tsuji, Nakayama and Ito, distributed control of redundant manipulators."""
