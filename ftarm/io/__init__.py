"""Files in and out: outputs written atomically, inputs read safely, tables for files and the
terminal."""
