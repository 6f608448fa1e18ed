"""The cadpath studio (browser front end on viser); ``cadpath.studio.state`` holds the document without viser."""
