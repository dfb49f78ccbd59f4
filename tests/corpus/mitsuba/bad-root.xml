<shape type="cube"/>
