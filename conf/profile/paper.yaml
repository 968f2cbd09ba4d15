# @package _global_
# The paper's sample and trial counts (the committed default): the section files hold these values.
profile: paper
