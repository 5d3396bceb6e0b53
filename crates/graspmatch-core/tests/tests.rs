//! Integration tests of graspmatch-core: one binary, one module per concern.

mod core {
    mod config;
    mod formulas;
    mod grid;
    mod index;
    mod matcher;
    mod properties;
    mod pyramid;
}
