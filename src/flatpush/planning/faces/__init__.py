"""Plans that switch faces: the search over face sequences, the pusher's transits between
faces (with Dubins paths), and the assembly of the segments into one plan."""
