"""The per-sample pipeline shared by the node and the tools: sensor model, configuration, counters."""
