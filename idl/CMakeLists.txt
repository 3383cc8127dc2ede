# idl: filled in by its owner
