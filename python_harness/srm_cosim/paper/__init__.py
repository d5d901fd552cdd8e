"""The paper's comparison: the table, the copper-loss bound, the angle searches and the study."""
