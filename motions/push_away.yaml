name: push_away
