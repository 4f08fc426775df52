"""Studies over many runs, on the model or in the graph: the campaign against the paper, push
margins, the certificate, Monte Carlo runs, command delays, swing-up starts and limits."""
