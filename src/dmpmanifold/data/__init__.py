"""data stage of dmpmanifold."""
