//! Joint-level control: slave PID, master friction compensation and damping.
