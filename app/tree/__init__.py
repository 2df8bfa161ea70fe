"""The TRACE application: the behaviour tree, its episodes and their benchmark."""
