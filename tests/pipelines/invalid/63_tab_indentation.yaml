name: p
stages:
	t: {kind: train}
