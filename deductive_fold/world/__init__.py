"""The cloth world: garments lying on a table, paper-like folds, fold primitives, a
virtual RGB-D camera and synthetic demonstrations rendered in the recording format."""
