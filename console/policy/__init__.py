"""The paper's policy: masked-depth spatial attention, SKNet, hierarchical LSTM; training and runner."""
