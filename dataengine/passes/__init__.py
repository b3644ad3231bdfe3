"""The two passes: pass 1 decides every episode into the manifest (plan, with its decision rows), pass 2
stages the retained ones (episode_writer) and packs and finishes the dataset (writer); source provenance."""
