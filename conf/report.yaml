report:
  decimals: 1
