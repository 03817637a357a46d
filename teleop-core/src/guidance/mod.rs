//! Virtual guidance (paper §5): virtual walls as implicit surfaces, the paper's force law, and
//! their rendering on the master through the inverse `G_p` map.
