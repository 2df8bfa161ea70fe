"""Training the learned segmenter: data (numpy only), the network and its training (torch)."""
