name: slumping
