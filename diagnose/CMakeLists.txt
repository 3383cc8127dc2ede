# diagnose: filled in by its owner
