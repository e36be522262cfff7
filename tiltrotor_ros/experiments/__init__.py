"""The paper's experiment grid (Sections 5-6) and its figures."""
