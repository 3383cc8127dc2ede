# plant: filled in by its owner
