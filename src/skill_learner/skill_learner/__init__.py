"""NN and epsilon-SVR skill learners trained from recorded bags, with a 100 Hz command stream."""
