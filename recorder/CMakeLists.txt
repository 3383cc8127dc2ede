# recorder: filled in by its owner
