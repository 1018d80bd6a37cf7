#!/bin/sh
# The layout of src/: import cycles between files, functions over 60 lines, structs over 20
# fields (the measure is tests/layout.rs, which fails on any outside src/control/ it does not
# list as left). Prints every one.
exec cargo test --release --test layout -- --nocapture "$@"
