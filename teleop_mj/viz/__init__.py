"""Review of finished runs: Rerun recordings and paper-style figures."""
