# road: filled in by its owner
