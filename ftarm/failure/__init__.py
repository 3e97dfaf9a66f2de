"""After the failure: what the arm still reaches with a joint locked, motions it can finish, the
locked URDF."""
