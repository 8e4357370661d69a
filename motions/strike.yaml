name: strike
