//! System tests of the sge runtime live in `tests/`.
