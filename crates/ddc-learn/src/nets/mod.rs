//! SAGCN networks (being written)
